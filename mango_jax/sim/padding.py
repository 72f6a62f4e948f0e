"""The MJX simulation test's padded object shape (host side, no JAX): hull slots and the
padded size of each hull's convex data (see :mod:`mango_jax.sim.mjx_batch`)."""
from __future__ import annotations

import dataclasses

import numpy as np

from mango_jax import objects as objects_lib

PARK_DISTANCE = 1.0e3           # m from the object body's origin, for unused hull slots
PLACEHOLDER_SIZE = 0.01         # m, edge scale of the placeholder tetrahedron
_PLACEHOLDER_VERTS = PLACEHOLDER_SIZE * np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]],
                                                 np.float64)
_PLACEHOLDER_FACES = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], np.int32)
MAX_FACE_VERTICES = 20          # MJX's bound on a hull polygon's vertices (mesh.py)


@dataclasses.dataclass(frozen=True)
class HullPad:
    """The padded object shape: hull slots and, per hull, vertices, polygon faces, vertices per
    face and edges. The default is the bound of the default decomposition (8 hulls of at most
    32 vertices: a convex polytope of V vertices has at most 2V-4 faces and 3V-6 edges; MJX
    merges coplanar faces into polygons of at most 20 vertices)."""
    n_hulls: int = 8
    n_vert: int = 32
    n_face: int = 60
    face_vert: int = 20
    n_edge: int = 90

    @classmethod
    def for_decomposition(cls, cfg: objects_lib.DecompositionConfig | None = None) -> "HullPad":
        cfg = cfg or objects_lib.DecompositionConfig()
        v = cfg.max_vertices_per_hull
        return cls(n_hulls=cfg.max_hulls, n_vert=v, n_face=2 * v - 4,
                   face_vert=MAX_FACE_VERTICES, n_edge=3 * v - 6)

    def check(self, n_hulls: int, name: str) -> None:
        if n_hulls > self.n_hulls:
            raise ValueError(f"object {name!r} has {n_hulls} convex hulls, more than the padded "
                             f"shape's {self.n_hulls} slots (HullPad.n_hulls)")


DEFAULT_PAD = HullPad.for_decomposition()


def placeholder_hull():
    """The mesh that fills an unused hull slot (trimesh, 1 cm tetrahedron)."""
    import trimesh
    return trimesh.Trimesh(_PLACEHOLDER_VERTS, _PLACEHOLDER_FACES, process=False)
