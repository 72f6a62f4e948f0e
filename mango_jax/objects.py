"""Object meshes: loading and repair, surface samples, mass properties, convex decomposition.

Frame convention: a mesh stays in its own frame as published upstream, in metres (the
benchmark's object frame, ``benchmark.md``). Nothing is recentred or rescaled; grasps, Gaussians
and the simulated free body all live in this frame.

Repairs (``ObjectMesh.repairs`` lists those that changed something): exact duplicate vertices
merged; degenerate, duplicate and unreferenced elements removed; winding made consistent per
connected piece and the whole mesh flipped if its signed volume is negative (normals outward);
triangle and quad holes filled. Many of the shipped meshes are not watertight (quadric
decimation of the upstream STLs left cracks between pieces); they cannot be closed without
changing the geometry, so they are kept as surfaces and flagged by ``mesh.is_watertight``.

Mass properties of a watertight mesh are exact (trimesh). An open mesh has no inside (the
surface integrals of a mesh with missing patches are meaningless: half the surface of some shipped
meshes is gone), so its solid is the union of its convex decomposition -- the same solid the
simulator collides with -- and a log line says so.

Convex decomposition uses CoACD, bounded in hull count and vertices per hull, and is cached on
disk by ``sha256(mesh) + config``: first ``mango_jax/data/convex/`` (committed, read-only),
then ``$MANGO_CACHE/convex`` (default ``~/.cache/mango_jax/convex``), where new results are
written atomically. ``python -m mango_jax.objects decompose --all --out mango_jax/data/convex``
precomputes the benchmark objects.
"""
from __future__ import annotations

import argparse
import dataclasses
import hashlib
import itertools
import json
import logging
import os
import sys
import time
from pathlib import Path

import numpy as np
import trimesh

from mango_jax import assets
from mango_jax.fileio import atomic_path

log = logging.getLogger(__name__)

COMMITTED_CONVEX = assets.PACKAGE_DATA / "convex"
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


@dataclasses.dataclass(frozen=True)
class MassProperties:
    """volume [m^3], mass [kg], com [3] (mesh frame), inertia [3,3] about the com (kg m^2)."""
    volume: float
    mass: float
    com: np.ndarray
    inertia: np.ndarray


@dataclasses.dataclass(frozen=True)
class DecompositionConfig:
    """CoACD settings. Few, small hulls keep MJX collision cheap.

    max_hulls: upper bound on hulls (CoACD merges down to it).
    max_vertices_per_hull: each hull is simplified to at most this many vertices.
    threshold: CoACD concavity threshold (lower = finer, slower).
    preprocess_resolution: voxel resolution of CoACD's manifold remesh of open meshes.
    resolution: CoACD's sampling resolution for the concavity metric.
    mcts_iterations, mcts_nodes, mcts_max_depth: CoACD's cut search budget.
    seed: CoACD's random seed (results are deterministic for a given seed).
    """
    max_hulls: int = 8
    max_vertices_per_hull: int = 32
    threshold: float = 0.15
    preprocess_resolution: int = 40
    resolution: int = 500
    mcts_iterations: int = 20
    mcts_nodes: int = 20
    mcts_max_depth: int = 2
    seed: int = 0

    def key(self) -> str:
        """Short stable hash of the settings (part of the cache file name)."""
        blob = json.dumps(dataclasses.asdict(self), sort_keys=True).encode()
        return hashlib.sha256(blob).hexdigest()[:12]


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
    raise KeyError(f"object {text!r} is neither a mesh file ({'/'.join(_MESH_SUFFIXES)}) "
                   "nor a benchmark name 'dataset+name' (e.g. 'ycb+banana')")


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
    if not np.isfinite(raw.vertices).all():
        raise ValueError(f"object mesh {path} has NaN/inf vertices; fix or re-export the file")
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


# ----------------------------------------------------------------------------- mass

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


# ----------------------------------------------------------------------------- decomposition

def cache_dirs() -> tuple[Path, Path]:
    """(committed read-only cache, user cache) for convex decompositions."""
    user = Path(os.environ.get("MANGO_CACHE", "~/.cache/mango_jax")).expanduser() / "convex"
    return COMMITTED_CONVEX, user


def _cache_name(obj: ObjectMesh, cfg: DecompositionConfig) -> str:
    return f"{obj.sha256[:20]}_{cfg.key()}.npz"


def save_hulls(path: Path, hulls: list[trimesh.Trimesh], meta: dict | None = None) -> None:
    """Write hulls as one npz (float32 vertices, int32 faces, per-hull counts), atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    v = np.concatenate([h.vertices for h in hulls]).astype(np.float32)
    f = np.concatenate([h.faces for h in hulls]).astype(np.int32)
    with atomic_path(path) as tmp:
        np.savez_compressed(tmp, vertices=v, faces=f,
                            n_vertices=np.array([len(h.vertices) for h in hulls], np.int32),
                            n_faces=np.array([len(h.faces) for h in hulls], np.int32),
                            meta=np.array(json.dumps(meta or {})))


def load_hulls(path: Path) -> list[trimesh.Trimesh]:
    """Read hulls written by ``save_hulls``; face indices are per hull."""
    with np.load(path) as z:
        v, f, nv, nf = z["vertices"], z["faces"], z["n_vertices"], z["n_faces"]
    vo, fo = np.concatenate([[0], np.cumsum(nv)]), np.concatenate([[0], np.cumsum(nf)])
    return [trimesh.Trimesh(v[vo[i]:vo[i + 1]].astype(np.float64), f[fo[i]:fo[i + 1]], process=False)
            for i in range(len(nv))]


def _bounded_hull(points: np.ndarray, max_vertices: int) -> trimesh.Trimesh | None:
    """Convex hull of ``points`` with at most ``max_vertices`` vertices (farthest-point subset)."""
    try:
        hull = trimesh.convex.convex_hull(points)
    except Exception:  # qhull fails on flat/degenerate point sets
        return None
    v = hull.vertices
    if len(v) > max_vertices:
        # Farthest-point subset of the hull's vertices keeps its extremes; the result is inside it.
        keep = [int(np.argmax(np.linalg.norm(v - v.mean(0), axis=1)))]
        d = np.linalg.norm(v - v[keep[0]], axis=1)
        while len(keep) < max_vertices:
            keep.append(int(np.argmax(d)))
            d = np.minimum(d, np.linalg.norm(v - v[keep[-1]], axis=1))
        try:
            hull = trimesh.convex.convex_hull(v[keep])
        except Exception:
            return None
    with np.errstate(invalid="ignore", divide="ignore"):  # flat hulls have zero volume
        if len(hull.vertices) < 4 or not hull.volume > 1e-10:
            return None
    return hull


def _run_coacd(mesh: trimesh.Trimesh, cfg: DecompositionConfig) -> list[trimesh.Trimesh]:
    import coacd  # imported lazily: a native library with its own logger

    coacd.set_log_level("error")
    parts = coacd.run_coacd(
        coacd.Mesh(np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces, np.int64)),
        threshold=cfg.threshold, max_convex_hull=cfg.max_hulls, preprocess_mode="auto",
        preprocess_resolution=cfg.preprocess_resolution, resolution=cfg.resolution,
        mcts_nodes=cfg.mcts_nodes, mcts_iterations=cfg.mcts_iterations,
        mcts_max_depth=cfg.mcts_max_depth, merge=True, decimate=True,
        max_ch_vertex=cfg.max_vertices_per_hull, seed=cfg.seed)
    hulls = [h for h in (_bounded_hull(np.asarray(v), cfg.max_vertices_per_hull) for v, _ in parts)
             if h is not None]
    if len(hulls) > cfg.max_hulls:  # CoACD's merge bound is soft; keep the largest
        hulls = sorted(hulls, key=lambda h: -h.volume)[:cfg.max_hulls]
    if not hulls:
        fallback = _bounded_hull(mesh.vertices, cfg.max_vertices_per_hull)
        if fallback is None:
            raise ValueError("convex decomposition produced no solid hull; the mesh is flat")
        hulls = [fallback]
    return hulls


def convex_decomposition(obj: ObjectMesh,
                         cfg: DecompositionConfig = DecompositionConfig()) -> list[trimesh.Trimesh]:
    """Convex hulls (each <= cfg.max_vertices_per_hull vertices, at most cfg.max_hulls of them),
    in the mesh frame. Cached on disk by mesh hash + config (see module docstring)."""
    committed, user = cache_dirs()
    fname = _cache_name(obj, cfg)
    for d in (committed, user):
        if (d / fname).is_file():
            return load_hulls(d / fname)
    t = time.perf_counter()
    hulls = _run_coacd(obj.mesh, cfg)
    save_hulls(user / fname, hulls, {"name": obj.name, "config": dataclasses.asdict(cfg),
                                     "seconds": round(time.perf_counter() - t, 2)})
    return hulls


def decompose_all(names: list[str], out: Path, cfg: DecompositionConfig = DecompositionConfig(),
                  ) -> list[dict]:
    """Decompose ``names`` into ``out`` (skipping cached ones); returns one record per object."""
    from tqdm import tqdm

    records = []
    for name in tqdm(names, desc="convex decomposition", unit="obj"):
        obj = load_object(name)
        path = out / _cache_name(obj, cfg)
        t = time.perf_counter()
        cached = path.is_file()
        if cached:
            hulls = load_hulls(path)
        else:
            hulls = _run_coacd(obj.mesh, cfg)
            save_hulls(path, hulls, {"name": obj.name, "config": dataclasses.asdict(cfg),
                                     "seconds": round(time.perf_counter() - t, 2)})
        records.append({"name": name, "file": path.name, "hulls": len(hulls),
                        "max_vertices": max(len(h.vertices) for h in hulls),
                        "seconds": round(time.perf_counter() - t, 2), "cached": cached})
    return records


def main(argv: list[str] | None = None) -> int:
    """CLI: ``python -m mango_jax.objects decompose [--all | NAME ...] [--out DIR]``."""
    p = argparse.ArgumentParser(prog="python -m mango_jax.objects")
    sub = p.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("decompose", help="precompute convex decompositions (cached)")
    d.add_argument("names", nargs="*", help="benchmark names (dataset+name) or mesh paths")
    d.add_argument("--all", action="store_true", help="all benchmark objects")
    d.add_argument("--out", type=Path, default=None,
                   help="output dir (default: the user cache; mango_jax/data/convex to commit)")
    args = p.parse_args(argv)
    names = assets.all_objects() if args.all else args.names
    if not names:
        p.error("name objects or pass --all")
    out = args.out or cache_dirs()[1]
    logging.basicConfig(level=logging.WARNING)
    for r in decompose_all(names, out):
        print(json.dumps(r), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
