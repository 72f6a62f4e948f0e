"""Objects (host side): repaired meshes, surface samples, convex decomposition, mass properties.

Frame convention: a mesh stays in its own frame as published upstream, in metres; grasps,
Gaussians and the simulated free body all live in this frame.

- :mod:`.mesh`: loading and repair (:class:`ObjectMesh`), area-uniform surface samples;
- :mod:`.decompose`: CoACD convex decomposition, cached by mesh hash (committed cache first);
- :mod:`.mass`: volume, mass, centre of mass and inertia at a density;
- :mod:`.shapes`: collision shapes (hulls, MuJoCo primitives), exact signed distances;
- :mod:`.primitives`: opt-in substitution of well-fitted hulls by primitives;
- :mod:`.fidelity`, :mod:`.fidelity_report`: mesh surface -> collision surface distance, volume;
- :mod:`.cli`: ``python -m mango_jax objects {decompose,fidelity}``.
"""
from mango_jax.objects.decompose import (COMMITTED_CONVEX, DecompositionConfig, bounded_hull,
                                         cache_dirs, convex_decomposition, decompose_all, is_cached,
                                         load_hulls, save_hulls)
from mango_jax.objects.mass import MassProperties, mass_properties
from mango_jax.objects.mesh import ObjectMesh, load_object, mesh_sha256, repair_mesh, surface_samples
from mango_jax.objects.primitives import PrimitiveConfig, substitute
from mango_jax.objects.shapes import CollisionPrimitive, is_primitive

__all__ = ["COMMITTED_CONVEX", "CollisionPrimitive", "DecompositionConfig", "MassProperties",
           "ObjectMesh", "PrimitiveConfig", "bounded_hull", "cache_dirs", "convex_decomposition",
           "decompose_all", "is_cached", "is_primitive", "load_hulls", "load_object",
           "mass_properties", "mesh_sha256", "repair_mesh", "save_hulls", "substitute",
           "surface_samples"]
