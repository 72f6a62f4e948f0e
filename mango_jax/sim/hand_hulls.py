"""Hand collision as convex hulls of each link's mesh (a robust-success variant, ``variants.py``).

The converted hand collides through one fitted primitive per link (``hands.mjcf``: box, capsule or
sphere, group 3). This module builds the alternative a reviewer could equally have chosen: per
link, the convex hull of the same surface the primitive was fitted to (``urdf.link_surface``:
the link's visual meshes, else its collision ones, read from the hand's URDF), bounded to
``max_vertices`` vertices (``objects.bounded_hull``: farthest-point subset of the hull's
vertices, so the bounded hull lies inside the exact one), in the link's body frame. It replaces
the link's ``<link>_collision`` geom in the scene spec with a mesh geom of the same contact bits,
friction and condim, so nothing else of the scene changes.

Built at scene time from the URDF meshes (no file is written); cached per process and hand.
"""
from __future__ import annotations

import functools

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from mango_jax import assets
from mango_jax import objects as objects_lib
from mango_jax.hands.urdf import link_surface, read_urdf

MAX_VERTICES = 32          # per link hull, the object hulls' bound (DecompositionConfig)


def _body_from_link(pos, quat_wxyz) -> np.ndarray:
    t = np.eye(4)
    w, x, y, z = quat_wxyz
    t[:3, :3] = Rotation.from_quat([x, y, z, w]).as_matrix()
    t[:3, 3] = pos
    return t


@functools.lru_cache(maxsize=None)
def link_hulls(hand_name: str, urdf_path: str, max_vertices: int = MAX_VERTICES) -> dict:
    """link name -> (vertices [V, 3] float64, faces [F, 3] int32) of the link's bounded convex
    hull in the link frame (``urdf_path``: the hand's URDF)."""
    tree = read_urdf(urdf_path)
    out = {}
    for name, link in tree.links.items():
        surf = link_surface(link)
        if surf is None:
            continue
        hull = objects_lib.bounded_hull(np.asarray(surf.vertices, np.float64), max_vertices)
        if hull is None:       # flat link surface: keep its primitive
            continue
        out[name] = (np.asarray(hull.vertices, np.float64), np.asarray(hull.faces, np.int32))
    return out


def apply(spec: mujoco.MjSpec, hand, max_vertices: int = MAX_VERTICES) -> int:
    """Replace every ``<link>_collision`` primitive of the hand's ``spec`` by its link's bounded
    mesh hull (same body, contact bits, group). Returns the number of geoms replaced; raises if
    a link with a collision geom has no hull."""
    hulls = link_hulls(hand.name, str(assets.hand_urdf(hand.name)), max_vertices)
    links = hand.meta["links"]
    n = 0
    for g in spec.geoms:
        if not g.name.endswith("_collision"):
            continue
        link = g.name[:-len("_collision")]
        if link not in hulls:
            raise ValueError(f"{hand.name}: link {link!r} has a collision primitive but no mesh "
                             "hull (flat or missing surface)")
        v, f = hulls[link]
        mesh = f"{link}_hull"
        spec.add_mesh(name=mesh, uservert=np.asarray(v, np.float32).ravel(),
                      userface=np.asarray(f, np.int32).ravel())
        t = _body_from_link(links[link]["pos"], links[link]["quat"])
        g.type = mujoco.mjtGeom.mjGEOM_MESH
        g.meshname = mesh
        g.size = [0.0, 0.0, 0.0]
        g.pos = t[:3, 3]
        q = Rotation.from_matrix(t[:3, :3]).as_quat()
        g.quat = [q[3], q[0], q[1], q[2]]
        n += 1
    return n
