"""Quality metrics of a primitive set against its mesh, and a disc rendering for contact sheets."""
from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial import cKDTree
from scipy.stats import spearmanr
from trimesh.curvature import discrete_mean_curvature_measure

from mango_jax.gaussians import raster
from mango_jax.gaussians.fit import Primitives
from mango_jax.gaussians.mesh import closest_faces, normalise_curvature, surface_samples, vertex_mean_curvature


def _rotmats(quats: np.ndarray) -> np.ndarray:
    import jax.numpy as jnp
    return np.asarray(raster.quat_to_rotmat(jnp.asarray(quats)))


def coverage(p: Primitives, points: np.ndarray, k: float = 2.0, chunk: int = 2048) -> float:
    """Share of points [P, 3] within Mahalanobis distance k of some primitive (inside its k-sigma plate)."""
    r = _rotmats(p.quats)
    inv_s = 1.0 / np.maximum(p.scales, 1e-9)
    hit = np.zeros(len(points), bool)
    for a in range(0, len(points), chunk):
        d = points[a:a + chunk, None, :] - p.means[None]          # [P, G, 3]
        local = np.einsum("pgi,gij->pgj", d, r) * inv_s[None]      # R^T d / s
        hit[a:a + chunk] = (np.sum(local ** 2, -1) <= k * k).any(1)
    return float(hit.mean())


def metrics(p: Primitives, mesh: trimesh.Trimesh, n_samples: int = 5000, seed: int = 1,
            curv_radius: float = 0.05) -> dict:
    """Per-object quality numbers.

    dist_mm_mean/_max: centre-to-surface distance (mm). coverage: share of mesh samples within 2 sigma.
    normal_deg_mean/_p95: angle between n_j and the closest face's normal (deg).
    thickness_ratio: median s1 / s3. size_curv_spearman: Spearman correlation between in-plane size
    sqrt(s2 s3) and the mean curvature around the primitive (negative = smaller where curved):
    |integrated mean curvature| in a ball of ``curv_radius`` x the bounding radius around the
    centre (trimesh), divided by the ball's disc area. size_curv_spearman_vertex: the same with the
    curvature of the nearest vertex (the selection score's H), which on meshes with few vertices
    on flat faces (boxes) is a corner's for every primitive.
    """
    _, dist, face = closest_faces(mesh, p.means)
    cosang = np.clip(np.sum(p.normals * mesh.face_normals[face], -1), -1.0, 1.0)
    ang = np.degrees(np.arccos(cosang))
    pts, _ = surface_samples(mesh, n_samples, seed)
    curv = normalise_curvature(vertex_mean_curvature(mesh))
    _, vid = cKDTree(mesh.vertices).query(p.means)
    size = np.sqrt(p.scales[:, 1] * p.scales[:, 2])
    rho_vertex = _spearman(size, curv[vid])
    r = curv_radius * float(np.linalg.norm(mesh.vertices - mesh.centroid, axis=1).max())
    h_ball = np.abs(discrete_mean_curvature_measure(mesh, p.means, r)) / (np.pi * r * r)
    rho = _spearman(size, h_ball)
    return {
        "dist_mm_mean": float(1e3 * dist.mean()), "dist_mm_max": float(1e3 * dist.max()),
        "coverage": coverage(p, pts),
        "normal_deg_mean": float(ang.mean()), "normal_deg_p95": float(np.percentile(ang, 95)),
        "thickness_ratio": float(np.median(p.scales[:, 0] / np.maximum(p.scales[:, 2], 1e-12))),
        "size_curv_spearman": rho, "size_curv_spearman_vertex": rho_vertex,
    }


def _spearman(a: np.ndarray, b: np.ndarray) -> float:
    return float(spearmanr(a, b).statistic) if np.ptp(a) > 0 and np.ptp(b) > 0 else float("nan")


def disc_polygons(p: Primitives, k: float = 2.0, n_vertices: int = 16) -> np.ndarray:
    """Oriented discs: each primitive's k-sigma ellipse in its plane (axes 1, 2). [G, n_vertices, 3]."""
    r = _rotmats(p.quats)
    t = np.linspace(0, 2 * np.pi, n_vertices, endpoint=False)
    circ = np.stack([np.cos(t), np.sin(t)], -1)                           # [V, 2]
    axes = r[:, :, 1:] * (k * p.scales[:, None, 1:])                       # [G, 3, 2]
    return p.means[:, None, :] + np.einsum("gij,vj->gvi", axes, circ)


def draw_discs(ax, p: Primitives, title: str = "", elev: float = 25.0, azim: float = 45.0) -> None:
    """Draw primitives as normal-coloured oriented discs on a matplotlib 3D axis."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection
    polys = disc_polygons(p)
    colors = np.clip(0.5 * (p.normals + 1.0), 0, 1)
    ax.add_collection3d(Poly3DCollection(polys, facecolors=colors, edgecolors="none", alpha=0.9))
    lo, hi = polys.reshape(-1, 3).min(0), polys.reshape(-1, 3).max(0)
    c, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo))
    ax.set_xlim(c[0] - half, c[0] + half)
    ax.set_ylim(c[1] - half, c[1] + half)
    ax.set_zlim(c[2] - half, c[2] + half)
    ax.view_init(elev=elev, azim=azim)
    ax.set_axis_off()
    if title:
        ax.set_title(title, fontsize=6)
