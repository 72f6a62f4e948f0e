"""Mesh-side geometry for Gaussian fitting: loading, validation, curvature, surface samples.

Everything here runs on the host (NumPy/trimesh); the jitted stages only see the arrays it returns.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh


class MeshError(ValueError):
    """An object mesh is unusable (no faces, NaN vertices, zero area); the message names the fix."""


@dataclass(frozen=True)
class MeshInput:
    """A validated object mesh and the name it is stored under.

    name: a benchmark name (``dataset+name``) or the file stem of a mesh path.
    mesh: triangle mesh, object frame, metres.
    """
    name: str
    mesh: trimesh.Trimesh
    sha256: str = ""
    repairs: tuple = ()


def _load_trimesh(name_or_path: str | Path) -> tuple[str, trimesh.Trimesh, str, tuple]:
    """Benchmark name or mesh path -> (name, repaired mesh, sha256, repairs) via mango_jax.objects."""
    from mango_jax import objects  # repaired meshes, shared with the rest of the project
    obj = objects.load_object(str(name_or_path))
    return obj.name, obj.mesh, obj.sha256, tuple(obj.repairs)


def validate_mesh(mesh: trimesh.Trimesh, label: str = "mesh") -> trimesh.Trimesh:
    """Raise MeshError if ``mesh`` cannot be fitted; returns it unchanged otherwise."""
    if not isinstance(mesh, trimesh.Trimesh):
        raise MeshError(f"{label}: expected a triangle mesh, got {type(mesh).__name__}; "
                        "load it with trimesh.load(path, force='mesh')")
    v = np.asarray(mesh.vertices)
    f = np.asarray(mesh.faces)
    if v.ndim != 2 or v.shape[1] != 3 or len(v) == 0:
        raise MeshError(f"{label}: vertices must be [V, 3] with V > 0, got shape {v.shape}")
    if f.ndim != 2 or len(f) == 0:
        raise MeshError(f"{label}: the mesh has no faces (shape {f.shape}); Gaussians are fitted to a "
                        "surface, so give a triangle mesh, not a point cloud")
    if not np.all(np.isfinite(v)):
        bad = int((~np.isfinite(v)).any(axis=1).sum())
        raise MeshError(f"{label}: {bad} vertices are NaN or infinite; repair the mesh "
                        "(e.g. mango_jax.objects.load_object) or drop those vertices")
    if not float(mesh.area) > 0.0:
        raise MeshError(f"{label}: the surface area is zero (all faces degenerate); check the file")
    return mesh


def load_mesh(name_or_path: str | Path | trimesh.Trimesh, name: str | None = None) -> MeshInput:
    """Benchmark object name (``dataset+name``), mesh path or Trimesh -> validated MeshInput."""
    if isinstance(name_or_path, trimesh.Trimesh):
        label = name or "mesh"
        return MeshInput(label, validate_mesh(name_or_path, label))
    label, mesh, sha, repairs = _load_trimesh(name_or_path)
    mesh, dropped = drop_duplicate_faces(mesh)
    if dropped:
        repairs = tuple(repairs) + (f"gaussians: dropped {dropped} faces duplicating earlier ones",)
    return MeshInput(name or label, validate_mesh(mesh, str(name_or_path)), sha, repairs)


def drop_duplicate_faces(mesh: trimesh.Trimesh) -> tuple[trimesh.Trimesh, int]:
    """Keep the first of faces that share a vertex set. A duplicate with reversed winding makes the
    nearest face's normal (targets, outward sign, metrics) a coin flip. Returns (mesh, n dropped)."""
    faces = np.asarray(mesh.faces)
    _, first = np.unique(np.sort(faces, axis=1), axis=0, return_index=True)
    if len(first) == len(faces):
        return mesh, 0
    keep = np.sort(first)
    out = trimesh.Trimesh(np.asarray(mesh.vertices), faces[keep], process=False)
    return out, len(faces) - len(keep)


def vertex_mean_curvature(mesh: trimesh.Trimesh) -> np.ndarray:
    """Unsigned discrete mean curvature per vertex: [V] float32, 1/metre.

    Edge-based (Cohen-Steiner & Morvan) estimate: each interior edge contributes
    length * dihedral angle / 2, split between its two vertices, divided by the vertex's
    barycentric area. Sharp edges (a cube's) get large values, flat faces zero.
    """
    v_count = len(mesh.vertices)
    curv = np.zeros(v_count)
    if len(mesh.face_adjacency) > 0:
        edges = mesh.face_adjacency_edges
        angles = mesh.face_adjacency_angles
        lengths = np.linalg.norm(mesh.vertices[edges[:, 0]] - mesh.vertices[edges[:, 1]], axis=1)
        contrib = 0.25 * lengths * angles  # half of |H| dA per edge, shared by its two ends
        np.add.at(curv, edges[:, 0], contrib)
        np.add.at(curv, edges[:, 1], contrib)
    area = np.zeros(v_count)
    np.add.at(area, mesh.faces.reshape(-1), np.repeat(mesh.area_faces / 3.0, 3))
    return (curv / np.maximum(area, 1e-12)).astype(np.float32)


def normalise_curvature(curv: np.ndarray, q: float = 99.0) -> np.ndarray:
    """|H| -> [0, 1]: divide by its q-th percentile and clip, so that a few noisy vertices
    do not squash every other value to zero."""
    top = float(np.percentile(curv, q)) if len(curv) else 0.0
    if top <= 0.0:
        return np.zeros_like(curv, dtype=np.float32)
    return np.clip(curv / top, 0.0, 1.0).astype(np.float32)


def surface_samples(mesh: trimesh.Trimesh, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Area-uniform surface samples: (points [n, 3], outward face normals [n, 3]) float32.
    Uses mango_jax.objects.surface_samples (the project's sampler) when it is present."""
    try:
        from mango_jax import objects
        return objects.surface_samples(objects.ObjectMesh(name="", mesh=mesh, repairs=(), sha256=""), n, seed)
    except ImportError:
        pass
    pts, face = trimesh.sample.sample_surface(mesh, n, seed=seed)
    return pts.astype(np.float32), mesh.face_normals[face].astype(np.float32)


def bounding_sphere(mesh: trimesh.Trimesh) -> tuple[np.ndarray, float]:
    """(centre [3], radius) of the axis-aligned bounding box's circumsphere, metres."""
    lo, hi = mesh.bounds
    centre = 0.5 * (lo + hi)
    return centre.astype(np.float32), float(0.5 * np.linalg.norm(hi - lo))


def closest_faces(mesh: trimesh.Trimesh, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closest surface points of ``points`` [P, 3]: (closest [P, 3], distance [P], face id [P])."""
    closest, dist, face = trimesh.proximity.closest_point(mesh, np.asarray(points, np.float64))
    return closest.astype(np.float32), dist.astype(np.float32), face.astype(np.int64)
