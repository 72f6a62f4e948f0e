"""Supervision targets: mesh normals encoded as RGB and depth, ray cast from views around the object.

Ray caster: trimesh's Embree backend (``trimesh.ray.ray_pyembree``, via the ``embreex`` package),
falling back to trimesh's pure-Python caster only when embreex is missing.
Camera convention (OpenCV): x right, y down, z forward; pixel (u, v) = (fx x/z + cx, fy y/z + cy),
pixel centres at integer + 0.5.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
import trimesh


class Cameras(NamedTuple):
    """C pinhole cameras (a pytree, so it passes through jit/vmap).

    rot: [C, 3, 3] world -> camera rotation.   trans: [C, 3] world -> camera translation (m).
    focal: [C] focal length in pixels (fx = fy).  centre: [C, 2] principal point (cx, cy), pixels.
    """
    rot: np.ndarray
    trans: np.ndarray
    focal: np.ndarray
    centre: np.ndarray


class Targets(NamedTuple):
    """Ray-cast supervision for C views of H x W pixels (float32).

    rgb: [C, H, W, 3] outward normal n encoded as (n + 1) / 2, background 0.
    depth: [C, H, W] camera-z depth in metres, 0 where no hit.   mask: [C, H, W] 1 where a ray hit.
    """
    rgb: np.ndarray
    depth: np.ndarray
    mask: np.ndarray


def fibonacci_directions(n: int) -> np.ndarray:
    """n roughly uniform unit vectors on the sphere: [n, 3]."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    phi = np.pi * (3.0 - np.sqrt(5.0)) * i
    r = np.sqrt(1.0 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """World -> camera rotation [3, 3] of a camera at ``eye`` looking at ``target``."""
    fwd = target - eye
    fwd = fwd / np.linalg.norm(fwd)
    up = np.array([0.0, 0.0, 1.0]) if abs(fwd[2]) < 0.95 else np.array([0.0, 1.0, 0.0])
    right = np.cross(fwd, up)
    right /= np.linalg.norm(right)
    down = np.cross(fwd, right)
    return np.stack([right, down, fwd], axis=0)


def orbit_cameras(centre: np.ndarray, radius: float, n_views: int, size: int,
                  fov_deg: float = 40.0, margin: float = 1.1) -> Cameras:
    """n_views cameras on a sphere around ``centre`` that all see the bounding sphere whole.

    centre: [3] metres; radius: bounding-sphere radius (m); size: image side H = W (pixels).
    """
    half = np.deg2rad(fov_deg) / 2.0
    dist = margin * radius / np.sin(half)
    focal = (size / 2.0) / np.tan(half)
    rots, trans = [], []
    for d in fibonacci_directions(n_views):
        eye = centre + dist * d
        r = look_at(eye, centre)
        rots.append(r)
        trans.append(-r @ eye)
    c = np.full((n_views, 2), size / 2.0)
    return Cameras(np.asarray(rots, np.float32), np.asarray(trans, np.float32),
                   np.full(n_views, focal, np.float32), c.astype(np.float32))


def _intersector(mesh: trimesh.Trimesh):
    try:
        from trimesh.ray.ray_pyembree import RayMeshIntersector
        return RayMeshIntersector(mesh)
    except ImportError:  # embreex missing: correct but ~50x slower
        from trimesh.ray.ray_triangle import RayMeshIntersector
        return RayMeshIntersector(mesh)


def render_targets(mesh: trimesh.Trimesh, cams: Cameras, size: int) -> Targets:
    """Ray cast ``mesh`` from every camera: normal-RGB, depth and hit mask at size x size pixels."""
    caster = _intersector(mesh)
    face_normals = np.asarray(mesh.face_normals)
    n_views = len(cams.focal)
    rgb = np.zeros((n_views, size, size, 3), np.float32)
    depth = np.zeros((n_views, size, size), np.float32)
    mask = np.zeros((n_views, size, size), np.float32)
    u, v = np.meshgrid(np.arange(size) + 0.5, np.arange(size) + 0.5)  # v rows, u columns
    for c in range(n_views):
        dirs_cam = np.stack([(u - cams.centre[c, 0]) / cams.focal[c],
                             (v - cams.centre[c, 1]) / cams.focal[c], np.ones_like(u)], -1).reshape(-1, 3)
        rot = cams.rot[c].astype(np.float64)
        eye = -rot.T @ cams.trans[c]
        dirs = dirs_cam @ rot  # camera -> world: R^T d, row-vector form
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        origins = np.broadcast_to(eye, dirs.shape)
        loc, ray, tri = caster.intersects_location(origins, dirs, multiple_hits=False)
        if len(ray) == 0:
            continue
        rows, cols = np.divmod(ray, size)
        z = (loc - eye) @ rot[2]
        rgb[c, rows, cols] = 0.5 * (face_normals[tri] + 1.0)
        depth[c, rows, cols] = z
        mask[c, rows, cols] = 1.0
    return Targets(rgb, depth, mask)


def depth_weight(depth: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Curvature-aware loss weight W = 1 + Norm(|dD/du| + |dD/dv|): [C, H, W] float32.

    Forward differences count only where both pixels hit the mesh (the background has no depth);
    Norm rescales to [0, 1] over each view's valid pixels; W = 1 on the background.
    """
    du = np.zeros_like(depth)
    dv = np.zeros_like(depth)
    ok_u = mask[:, :, 1:] * mask[:, :, :-1]
    ok_v = mask[:, 1:, :] * mask[:, :-1, :]
    du[:, :, :-1] = np.abs(depth[:, :, 1:] - depth[:, :, :-1]) * ok_u
    dv[:, :-1, :] = np.abs(depth[:, 1:, :] - depth[:, :-1, :]) * ok_v
    g = (du + dv) * mask
    out = np.ones_like(depth)
    for c in range(len(depth)):
        valid = mask[c] > 0
        if not valid.any():
            continue
        lo, hi = g[c][valid].min(), g[c][valid].max()
        if hi > lo:
            out[c][valid] = 1.0 + (g[c][valid] - lo) / (hi - lo)
    return out.astype(np.float32)
