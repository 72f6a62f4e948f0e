"""Objects (host side): repaired meshes, surface samples, convex decomposition, mass properties.

Frame convention: a mesh stays in its own frame as published upstream, in metres; grasps,
Gaussians and the simulated free body all live in this frame.

- :mod:`.mesh`: loading and repair (:class:`ObjectMesh`), area-uniform surface samples;
- :mod:`.decompose`: CoACD convex decomposition, cached by mesh hash (committed cache first);
- :mod:`.mass`: volume, mass, centre of mass and inertia at a density;
- :mod:`.cli`: ``python -m mango_jax objects decompose``.
"""
from mango_jax.objects.decompose import (COMMITTED_CONVEX, DecompositionConfig, bounded_hull,
                                         cache_dirs, convex_decomposition, decompose_all, load_hulls,
                                         save_hulls)
from mango_jax.objects.mass import MassProperties, mass_properties
from mango_jax.objects.mesh import ObjectMesh, load_object, mesh_sha256, repair_mesh, surface_samples

__all__ = ["COMMITTED_CONVEX", "DecompositionConfig", "MassProperties", "ObjectMesh", "bounded_hull",
           "cache_dirs", "convex_decomposition", "decompose_all", "load_hulls", "load_object",
           "mass_properties", "mesh_sha256", "repair_mesh", "save_hulls", "surface_samples"]
