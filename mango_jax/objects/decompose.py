"""Convex decomposition of objects (host side): CoACD, bounded in hull count and vertices per hull.

Results are cached on disk by ``sha256(mesh) + config``: first the committed, read-only
``mango_jax/data/convex/`` (package data), then ``$MANGO_CACHE/convex`` (default
``~/.cache/mango_jax/convex``), where new results are written atomically.
``python -m mango_jax objects decompose --all --out mango_jax/data/convex`` precomputes the
benchmark objects into the committed cache.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import shutil
import time
from pathlib import Path

import numpy as np
import trimesh

from mango_jax import assets
from mango_jax.assets.fileio import atomic_path
from mango_jax.objects.mesh import ObjectMesh, load_object

COMMITTED_CONVEX = assets.package_data("convex")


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


def bounded_hull(points: np.ndarray, max_vertices: int) -> trimesh.Trimesh | None:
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
    hulls = [h for h in (bounded_hull(np.asarray(v), cfg.max_vertices_per_hull) for v, _ in parts)
             if h is not None]
    if len(hulls) > cfg.max_hulls:  # CoACD's merge bound is soft; keep the largest
        hulls = sorted(hulls, key=lambda h: -h.volume)[:cfg.max_hulls]
    if not hulls:
        fallback = bounded_hull(mesh.vertices, cfg.max_vertices_per_hull)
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


def load_checked(names: list[str]) -> list[ObjectMesh]:
    """Load and check every mesh before any decomposition starts: one ValueError lists every
    object that cannot be decomposed (unreadable, NaN vertices, flat, unknown name). Missing
    assets (AssetError) raise at once: one fix serves them all."""
    if len(names) == 1:
        return [load_object(names[0])]      # its own error, unwrapped
    objs, bad = [], []
    for name in names:
        try:
            objs.append(load_object(name))
        except (ValueError, KeyError) as e:
            bad.append(f"{name}: {e.args[0] if isinstance(e, KeyError) and e.args else e}")
    if bad:
        raise ValueError(f"{len(bad)} of {len(names)} objects cannot be decomposed (nothing was "
                         "started); fix or leave out:\n  " + "\n  ".join(bad))
    return objs


def decompose_all(names: list[str], out: Path, cfg: DecompositionConfig = DecompositionConfig(),
                  ) -> list[dict]:
    """Decompose ``names`` into ``out`` (skipping cached ones), after checking every mesh
    (:func:`load_checked`); returns one record per object."""
    from tqdm import tqdm

    records = []
    for name, obj in zip(names, tqdm(load_checked(names), desc="convex decomposition", unit="obj")):
        path = out / _cache_name(obj, cfg)
        t = time.perf_counter()
        cached = path.is_file()
        # a result already in either cache is copied, not recomputed (CoACD takes seconds to
        # minutes per object): filling the committed folder from the user cache costs nothing
        hit = None if cached else next((d / path.name for d in cache_dirs() if (d / path.name).is_file()), None)
        if cached:
            hulls = load_hulls(path)
        elif hit is not None:
            hulls = load_hulls(hit)
            with atomic_path(path) as tmp:
                shutil.copyfile(hit, tmp)
        else:
            hulls = _run_coacd(obj.mesh, cfg)
            save_hulls(path, hulls, {"name": obj.name, "config": dataclasses.asdict(cfg),
                                     "seconds": round(time.perf_counter() - t, 2)})
        records.append({"name": name, "file": path.name, "hulls": len(hulls),
                        "max_vertices": max(len(h.vertices) for h in hulls),
                        "seconds": round(time.perf_counter() - t, 2), "cached": cached})
    return records


def is_cached(obj: ObjectMesh, cfg: DecompositionConfig = DecompositionConfig()) -> bool:
    """Whether ``obj``'s decomposition under ``cfg`` is in the committed or the user cache."""
    return any((d / _cache_name(obj, cfg)).is_file() for d in cache_dirs())
