"""Collision primitives fitted to link meshes, for fast MJX contact.

Every link mesh is replaced by one primitive (capsule, box or sphere) chosen by the smallest
symmetric surface distance between primitive and mesh. MJX evaluates every candidate geom pair
every step, so few, simple geoms are what makes batched rollouts fast; the distance is reported
so users can see what fidelity that costs.

Conventions: a primitive lives in its link frame, ``pos [3]`` metres, ``quat [4]`` wxyz,
``size`` in MuJoCo's convention (capsule: radius, half-length along local z; box: half extents;
sphere: radius).
"""
from __future__ import annotations

import dataclasses

import numpy as np
import trimesh
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

KINDS = ("capsule", "box", "sphere")


@dataclasses.dataclass(frozen=True)
class FitConfig:
    samples: int = 3000            # surface samples per mesh used to score candidates
    seed: int = 0
    kinds: tuple[str, ...] = KINDS
    # Candidate radii as percentiles of the samples' distance to the axis / centre: the best
    # fit of a non-cylindrical link lies between its inscribed and circumscribed radius.
    radius_percentiles: tuple[float, ...] = (50.0, 65.0, 80.0, 90.0, 100.0)
    box_scales: tuple[float, ...] = (0.85, 0.92, 1.0)


@dataclasses.dataclass(frozen=True)
class Primitive:
    kind: str
    pos: np.ndarray    # [3] in link frame
    quat: np.ndarray   # [4] wxyz
    size: np.ndarray   # [3] MuJoCo geom size (unused entries 0)
    mean_dist_mm: float  # symmetric mean surface distance to the mesh
    p95_dist_mm: float   # 95th percentile of the two-sided distances


def _quat_wxyz(rot: np.ndarray) -> np.ndarray:
    x, y, z, w = Rotation.from_matrix(rot).as_quat()
    q = np.array([w, x, y, z])
    return q if q[0] >= 0 else -q


def _sdf_local(kind: str, size: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Signed distance of local points p [n,3] to a primitive centred at the origin."""
    if kind == "sphere":
        return np.linalg.norm(p, axis=1) - size[0]
    if kind == "capsule":
        z = np.clip(p[:, 2], -size[1], size[1])
        return np.linalg.norm(p - np.stack([0 * z, 0 * z, z], 1), axis=1) - size[0]
    if kind == "box":
        q = np.abs(p) - size
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
        return outside + np.minimum(q.max(axis=1), 0.0)
    raise ValueError(f"unknown primitive kind {kind!r}; valid: {KINDS}")


def _primitive_mesh(kind: str, size: np.ndarray) -> trimesh.Trimesh:
    if kind == "sphere":
        return trimesh.creation.icosphere(subdivisions=2, radius=size[0])
    if kind == "capsule":
        return trimesh.creation.capsule(height=2 * size[1], radius=size[0], count=[16, 16])
    return trimesh.creation.box(extents=2 * size)


def _score(kind, size, rot, centre, pts, tree, rng) -> tuple[float, float]:
    local = (pts - centre) @ rot
    d_mesh_to_prim = np.abs(_sdf_local(kind, size, local))
    prim = _primitive_mesh(kind, size)
    ps, _ = trimesh.sample.sample_surface(prim, len(pts), seed=int(rng.integers(1 << 31)))
    d_prim_to_mesh, _ = tree.query(ps @ rot.T + centre)
    both = np.concatenate([d_mesh_to_prim, d_prim_to_mesh])
    return 0.5 * (d_mesh_to_prim.mean() + d_prim_to_mesh.mean()), float(np.percentile(both, 95))


def fit_primitive(mesh: trimesh.Trimesh, cfg: FitConfig = FitConfig()) -> Primitive:
    """Fit the best primitive to ``mesh`` (vertices in link frame, metres)."""
    if mesh.faces.shape[0] == 0 or mesh.area <= 0:
        raise ValueError("cannot fit a collision primitive to a mesh with no surface area")
    rng = np.random.default_rng(cfg.seed)
    pts, _ = trimesh.sample.sample_surface(mesh, cfg.samples, seed=cfg.seed)
    tree = cKDTree(pts)
    to_origin, extents = trimesh.bounds.oriented_bounds(pts)
    # oriented_bounds returns the transform taking points into the box frame.
    box_rot = to_origin[:3, :3].T
    centre = -box_rot @ to_origin[:3, 3]
    order = np.argsort(extents)[::-1]  # longest axis first
    long_axis = box_rot[:, order[0]]
    cands = []
    if "box" in cfg.kinds:
        for s in cfg.box_scales:
            cands.append(("box", extents / 2 * s, box_rot))
    if "capsule" in cfg.kinds:
        # local z = longest axis; keep a right-handed frame
        x = box_rot[:, order[1]]
        rot = np.stack([x, np.cross(long_axis, x), long_axis], 1)
        rel = pts - centre
        radial = np.linalg.norm(rel - np.outer(rel @ long_axis, long_axis), axis=1)
        for pc in cfg.radius_percentiles:
            r = max(float(np.percentile(radial, pc)), 1e-4)
            h = max(extents[order[0]] / 2 - r, 1e-4)  # MuJoCo needs a positive half-length
            cands.append(("capsule", np.array([r, h, 0.0]), rot))
    if "sphere" in cfg.kinds:
        dist = np.linalg.norm(pts - centre, axis=1)
        for pc in cfg.radius_percentiles:
            cands.append(("sphere", np.array([max(float(np.percentile(dist, pc)), 1e-4), 0, 0]),
                          np.eye(3)))
    best = None
    for kind, size, rot in cands:
        mean, p95 = _score(kind, size, rot, centre, pts, tree, rng)
        if best is None or mean < best[0]:
            best = (mean, p95, kind, size, rot)
    mean, p95, kind, size, rot = best
    return Primitive(kind=kind, pos=centre, quat=_quat_wxyz(rot), size=np.asarray(size, float),
                     mean_dist_mm=1e3 * mean, p95_dist_mm=1e3 * p95)
