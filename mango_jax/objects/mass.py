"""Mass properties of objects (host side) at a density, for the simulated free body.

Mass properties of a watertight mesh are exact (trimesh). An open mesh has no inside (the
surface integrals of a mesh with missing patches are meaningless: half the surface of some shipped
meshes is gone), so its solid is the union of its convex decomposition -- the same solid the
simulator collides with -- and a log line says so.
"""
from __future__ import annotations

import dataclasses
import logging

import numpy as np
import trimesh

from mango_jax.objects.decompose import DecompositionConfig, convex_decomposition
from mango_jax.objects.mesh import ObjectMesh

log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class MassProperties:
    """volume [m^3], mass [kg], com [3] (mesh frame), inertia [3,3] about the com (kg m^2)."""
    volume: float
    mass: float
    com: np.ndarray
    inertia: np.ndarray


def mass_properties(obj: ObjectMesh, density: float = 500.0,
                    cfg: DecompositionConfig | None = None) -> MassProperties:
    """Volume, mass, centre of mass and inertia about it at ``density`` kg/m^3.

    A watertight mesh is integrated exactly. An open mesh has no inside, so its solid is taken to
    be the union of its convex decomposition (``cfg``, default config; cached), which is also the
    solid the simulator collides with; a log line says so.
    """
    if not density > 0:
        raise ValueError(f"density={density} must be positive (kg/m^3; benchmark uses 500)")
    if obj.mesh.is_watertight:
        solid = obj.mesh
    else:
        hulls = convex_decomposition(obj, cfg or DecompositionConfig())
        solid = _union(hulls)
        log.info("%s: not watertight; mass properties from the union of its %d convex hulls "
                 "(volume %.3e m^3; open-surface integral %.3e)", obj.name, len(hulls),
                 solid.volume, obj.mesh.volume)
    mp = trimesh.Trimesh(solid.vertices, solid.faces, process=False).mass_properties
    vol = float(mp["volume"])
    if not vol > 1e-12:
        raise ValueError(f"object {obj.name!r} has zero volume; pass a solid object's mesh")
    mass = density * vol
    return MassProperties(volume=vol, mass=mass, com=np.asarray(mp["center_mass"], np.float64),
                          inertia=np.asarray(mp["inertia"] / mp["mass"] * mass, np.float64))


def _union(hulls: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    """Watertight union of convex hulls (manifold3d); overlapping hulls count once."""
    if len(hulls) == 1:
        return hulls[0]
    return trimesh.boolean.union(hulls, engine="manifold")
