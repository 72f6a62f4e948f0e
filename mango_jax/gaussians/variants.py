"""Ablation variants with the same budget G (paper Sec. IV, Q5 and Q6), built straight from the mesh.

* ``mesh_fitted``: curvature-adaptive sampling (farthest-point sampling under a metric stretched by
  1 + alpha * H) and a local quadric fit per sample (principal directions and curvatures give the
  in-plane axes, the fit residual the thickness).
* ``point_cloud``: farthest-point samples with face normals and no covariance; ``scales`` holds a
  nominal isotropic spacing (half the mean nearest-neighbour distance) so that the arrays keep one
  schema, and the npz records ``has_covariance=False``.
Both return ``fit.Primitives`` with the same frame convention (R[:, 0] = outward normal, scales sorted).
"""
from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from mango_jax.gaussians.fit import Primitives
from mango_jax.gaussians.mesh import (closest_faces, normalise_curvature, surface_samples,
                                      vertex_mean_curvature)


def farthest_point_sampling(points: np.ndarray, n: int, seed: int, weight: np.ndarray | None = None) -> np.ndarray:
    """Indices [n] of a farthest-point subset of points [P, 3]; with ``weight`` [P] > 0 the distance to
    the chosen set is multiplied by it, so heavy regions are sampled more densely."""
    if n > len(points):
        raise ValueError(f"cannot pick {n} points from {len(points)} samples; raise the sample count")
    w = np.ones(len(points)) if weight is None else np.asarray(weight, np.float64)
    rng = np.random.default_rng(seed)
    idx = np.empty(n, np.int64)
    idx[0] = rng.integers(len(points))
    d = np.full(len(points), np.inf)
    for i in range(1, n):
        d = np.minimum(d, np.linalg.norm(points - points[idx[i - 1]], axis=1) * w)
        idx[i] = int(np.argmax(d))
    return idx


def _frames_to_quats(r: np.ndarray) -> np.ndarray:
    """Rotation matrices [G, 3, 3] (det fixed to +1 by flipping column 2) -> wxyz quaternions [G, 4], w >= 0."""
    r = r.copy()
    r[:, :, 2] *= np.where(np.linalg.det(r) < 0, -1.0, 1.0)[:, None]
    xyzw = Rotation.from_matrix(r).as_quat()
    q = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], -1)
    return (q * np.where(q[:, :1] < 0, -1.0, 1.0)).astype(np.float32)


def _tangent_frame(n: np.ndarray) -> np.ndarray:
    """Right-handed frames [G, 3, 3] with column 0 = n [G, 3]."""
    a = np.where(np.abs(n[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    t1 = np.cross(n, a)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(n, t1)
    return np.stack([n, t1, t2], -1)


def point_cloud(mesh: trimesh.Trimesh, budget: int = 256, seed: int = 0, n_samples: int = 20000) -> Primitives:
    """G farthest-point samples with outward face normals (no covariance; nominal isotropic scale)."""
    pts, nrm = surface_samples(mesh, n_samples, seed)
    idx = farthest_point_sampling(pts, budget, seed)
    p, n = pts[idx], nrm[idx]
    d, _ = cKDTree(p).query(p, k=2)
    s = np.full((budget, 3), 0.5 * float(np.mean(d[:, 1])), np.float32)
    q = _frames_to_quats(_tangent_frame(n.astype(np.float64)))
    return Primitives(p.astype(np.float32), q, s, n.astype(np.float32), np.ones(budget, np.float32))


def mesh_fitted(mesh: trimesh.Trimesh, budget: int = 256, seed: int = 0, n_samples: int = 20000,
                alpha: float = 2.0, neighbours: int | None = None, tau_l: float = 2e-4) -> Primitives:
    """Curvature-adaptive samples with local quadric fits.

    alpha: curvature stretch of the sampling metric (1 + alpha * H, H in [0, 1]).
    neighbours: samples per local fit (default 2 * n_samples / budget, about twice a primitive's share).
    In-plane std devs: RMS tangent extent of the neighbourhood along each principal direction, capped
    at 1 / (2 |kappa|) so that plates on curved or sharp patches stay small; thickness: the quadric fit's
    RMS residual, floored at tau_l.
    """
    pts, face_n = surface_samples(mesh, n_samples, seed)
    curv = normalise_curvature(vertex_mean_curvature(mesh))
    _, vid = cKDTree(mesh.vertices).query(pts)
    h = curv[vid]
    idx = farthest_point_sampling(pts, budget, seed, weight=1.0 + alpha * h)
    centres = pts[idx].astype(np.float64)
    k = neighbours or max(16, 2 * n_samples // budget)
    _, nb = cKDTree(pts).query(centres, k=k)
    g = budget
    frames = np.zeros((g, 3, 3))
    scales = np.zeros((g, 3))
    for j in range(g):
        q = pts[nb[j]].astype(np.float64) - centres[j]
        # PCA normal, signed towards the samples' face normals.
        _, _, vt = np.linalg.svd(q - q.mean(0), full_matrices=False)
        n = vt[2] * (1.0 if vt[2] @ face_n[nb[j]].mean(0) >= 0 else -1.0)
        t1, t2 = vt[0], np.cross(n, vt[0])
        x, y, z = q @ t1, q @ t2, q @ n
        a = np.stack([x * x, x * y, y * y, x, y, np.ones_like(x)], 1)
        coef, *_ = np.linalg.lstsq(a, z, rcond=None)
        resid = z - a @ coef
        shape = np.array([[2 * coef[0], coef[1]], [coef[1], 2 * coef[2]]])
        kappa, vec = np.linalg.eigh(shape)
        dirs = vec.T @ np.stack([t1, t2])  # [2, 3] principal directions in 3D
        ext = np.sqrt(np.mean((q @ dirs.T) ** 2, 0))  # RMS extent along each
        sig = np.minimum(ext, 0.5 / np.maximum(np.abs(kappa), 1e-9))
        thick = max(float(np.sqrt(np.mean(resid ** 2))), tau_l)
        order = np.argsort(sig)
        frames[j] = np.stack([n, dirs[order[0]], dirs[order[1]]], -1)
        scales[j] = [min(thick, sig.min()), sig[order[0]], sig[order[1]]]
    # Outward sign from the nearest face (as in stage 4 of the Gaussian pipeline).
    _, _, face = closest_faces(mesh, centres)
    flip = np.where(np.sum(frames[:, :, 0] * mesh.face_normals[face], -1) < 0, -1.0, 1.0)
    frames[:, :, 0] *= flip[:, None]
    normals = frames[:, :, 0]
    return Primitives(centres.astype(np.float32), _frames_to_quats(frames), scales.astype(np.float32),
                      normals.astype(np.float32), np.ones(g, np.float32))
