"""Object meshes (host side): loading and repair, surface samples.

Frame convention: a mesh stays in its own frame as published upstream, in metres (the
benchmark's object frame, ``benchmark.md``). Nothing is recentred or rescaled; grasps, Gaussians
and the simulated free body all live in this frame.

Repairs (``ObjectMesh.repairs`` lists those that changed something): exact duplicate vertices
merged; degenerate, duplicate and unreferenced elements removed; winding made consistent per
connected piece and the whole mesh flipped if its signed volume is negative (normals outward);
triangle and quad holes filled. Many of the shipped meshes are not watertight (quadric
decimation of the upstream STLs left cracks between pieces); they cannot be closed without
changing the geometry, so they are kept as surfaces and flagged by ``mesh.is_watertight``.
"""
from __future__ import annotations

import dataclasses
import hashlib
import itertools
import os
from pathlib import Path

import numpy as np
import trimesh

from mango_jax import assets

_MESH_SUFFIXES = (".ply", ".stl", ".obj")


@dataclasses.dataclass(frozen=True)
class ObjectMesh:
    """A repaired object mesh.

    name: ``dataset+name`` for benchmark objects, else the file stem.
    mesh: repaired trimesh, metres, in the mesh's own frame.
    repairs: human-readable list of what was repaired (empty if nothing was needed).
    sha256: hash of the float32 vertices and int32 faces (cache key).
    """
    name: str
    mesh: trimesh.Trimesh
    repairs: tuple[str, ...]
    sha256: str


# ----------------------------------------------------------------------------- loading

def _resolve(name_or_path: str | os.PathLike) -> tuple[str, Path]:
    text = os.fspath(name_or_path)
    path = Path(text).expanduser()
    if path.suffix.lower() in _MESH_SUFFIXES:
        if not path.is_file():
            raise assets.AssetError(f"object mesh {path} does not exist; pass an existing "
                                    "PLY/STL/OBJ file or a benchmark name such as 'ycb+banana'")
        return path.stem, path
    if "+" in text:
        return text, assets.object_path(text)  # KeyError / AssetError name the fix
    from mango_jax.assets.resolve import LIST_OBJECTS, UnknownObjectError
    raise UnknownObjectError(f"object {text!r} is neither a mesh file ({'/'.join(_MESH_SUFFIXES)}) "
                             f"nor a benchmark name 'dataset+name' (e.g. 'ycb+banana'); list them "
                             f"with `{LIST_OBJECTS}`")


def mesh_sha256(mesh: trimesh.Trimesh) -> str:
    """sha256 of float32 vertices [V,3] and int32 faces [F,3] (little-endian)."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(mesh.vertices, dtype="<f4").tobytes())
    h.update(np.ascontiguousarray(mesh.faces, dtype="<i4").tobytes())
    return h.hexdigest()


def repair_mesh(mesh: trimesh.Trimesh) -> tuple[trimesh.Trimesh, tuple[str, ...]]:
    """Repair a copy of ``mesh``; returns it with the list of repairs that changed something."""
    m = trimesh.Trimesh(np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces, np.int64),
                        process=False)
    done = []
    nv = len(m.vertices)
    m.merge_vertices()
    if len(m.vertices) < nv:
        done.append(f"merged {nv - len(m.vertices)} duplicate vertices")
    nf = len(m.faces)
    m.update_faces(m.nondegenerate_faces())
    if len(m.faces) < nf:
        done.append(f"removed {nf - len(m.faces)} degenerate faces")
    nf = len(m.faces)
    m.update_faces(m.unique_faces())
    if len(m.faces) < nf:
        done.append(f"removed {nf - len(m.faces)} duplicate faces")
    nv = len(m.vertices)
    m.remove_unreferenced_vertices()
    if len(m.vertices) < nv:
        done.append(f"removed {nv - len(m.vertices)} unreferenced vertices")
    if len(m.faces) == 0:
        return m, tuple(done)
    if not m.is_winding_consistent:
        faces = m.faces.copy()
        trimesh.repair.fix_winding(m)
        done.append(f"made winding consistent ({int((m.faces != faces).any(1).sum())} faces flipped)")
    # Signed volume < 0 means the consistently wound surface faces inward.
    if m.volume < 0:
        m.invert()
        done.append("inverted all faces (normals pointed inward)")
    if not m.is_watertight:
        n_filled = _fill_small_holes(m)
        if n_filled:
            done.append(f"filled triangle/quad holes with {n_filled} faces")
        if not m.is_watertight:
            done.append("not watertight (open cracks kept)")
    return m, tuple(done)


def _fill_small_holes(m: trimesh.Trimesh) -> int:
    """Close boundary loops of 3 or 4 edges in place; larger loops are cracks whose filling
    would invent geometry, so they stay open. Returns the number of holes filled."""
    import networkx as nx  # trimesh dependency

    boundary = m.edges[trimesh.grouping.group_rows(m.edges_sorted, require_count=1)]
    if len(boundary) < 3:
        return 0
    # Only loops whose boundary edges run head to tail are holes in one consistently wound piece;
    # other short cycles are gaps between pieces, and filling them would add wrong faces.
    directed = {tuple(e) for e in boundary.tolist()}
    existing = {tuple(f) for f in np.sort(m.faces, axis=1).tolist()}
    new = []
    for h in nx.cycle_basis(nx.from_edgelist(boundary)):
        if len(h) > 4:
            continue
        ring = h if all((h[i], h[(i + 1) % len(h)]) in directed for i in range(len(h))) else h[::-1]
        if all((ring[i], ring[(i + 1) % len(ring)]) in directed for i in range(len(ring))):
            r = ring[::-1]  # the filling face runs against the boundary
            fill = [[r[0], r[1], r[2]]] + ([[r[0], r[2], r[3]]] if len(r) == 4 else [])
            # The rim of a lone triangle (or of a lone pair) is such a loop too: filling it would
            # add the same faces reversed, a zero-thickness sliver with no defined outside.
            if any(tuple(sorted(t)) in existing for t in itertools.combinations(r, 3)):
                continue
            new += fill
    if not new:
        return 0
    m.faces = np.concatenate([m.faces, np.asarray(new, np.int64)])
    holes = new
    return len(holes)  # faces added


def load_object(name_or_path: str | os.PathLike) -> ObjectMesh:
    """Load and repair an object: a benchmark name ``'ycb+banana'`` or a PLY/STL/OBJ path."""
    name, path = _resolve(name_or_path)
    try:
        raw = trimesh.load(path, force="mesh", process=False)
    except Exception as e:  # trimesh raises many types for unreadable files
        raise ValueError(f"cannot read object mesh {path}: {e}; pass a valid PLY/STL/OBJ file") from e
    if not isinstance(raw, trimesh.Trimesh) or len(raw.faces) == 0:
        raise ValueError(f"object mesh {path} has no faces; pass a triangle mesh (PLY/STL/OBJ)")
    bad = np.flatnonzero(~np.isfinite(raw.vertices).all(axis=1))
    if len(bad):
        raise ValueError(f"object mesh {path} has NaN/inf coordinates in {len(bad)} of its "
                         f"{len(raw.vertices)} vertices (the first: vertex {bad[0]}); fix or "
                         "re-export the file")
    mesh, repairs = repair_mesh(raw)
    if len(mesh.faces) == 0:
        raise ValueError(f"object mesh {path} has only degenerate faces; pass a real surface")
    if len(mesh.vertices) < 4 or _hull_volume(mesh.vertices) <= 1e-12:
        raise ValueError(f"object mesh {path} encloses zero volume (flat or degenerate); "
                         "pass a solid object's mesh")
    return ObjectMesh(name=name, mesh=mesh, repairs=repairs, sha256=mesh_sha256(mesh))


def _hull_volume(points: np.ndarray) -> float:
    try:
        return float(trimesh.convex.convex_hull(points).volume)
    except Exception:  # qhull fails on flat point sets
        return 0.0


# ----------------------------------------------------------------------------- sampling

def surface_samples(obj: ObjectMesh, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Area-uniform surface points [n,3] and their outward face normals [n,3], float32."""
    if n <= 0:
        raise ValueError(f"surface_samples: n={n} must be positive")
    rng = np.random.default_rng(seed)
    m = obj.mesh
    area = m.area_faces
    face = rng.choice(len(m.faces), size=n, p=area / area.sum())
    uv = rng.random((n, 2))
    flip = uv.sum(1) > 1.0  # fold the unit square onto the triangle
    uv[flip] = 1.0 - uv[flip]
    tri = m.triangles[face]
    pts = tri[:, 0] + uv[:, :1] * (tri[:, 1] - tri[:, 0]) + uv[:, 1:] * (tri[:, 2] - tri[:, 0])
    return pts.astype(np.float32), m.face_normals[face].astype(np.float32)
