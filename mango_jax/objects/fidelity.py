"""Collision fidelity of objects (host side, numpy): how far the collision surface (the union of
an object's collision shapes: convex hulls, optionally primitives, :mod:`.primitives`) lies from
the object's mesh surface, and how much volume it adds or misses.

- **surface distance**: ``n_surface`` area-uniform samples of the mesh surface (fixed seed), each
  at its exact signed distance to the boundary of the union (:func:`.shapes.union_signed_distance`):
  mean / p95 / max of |d| in mm, split by side: *outside* samples lie outside every shape (the
  collision surface runs inside the true surface: material missing, e.g. thin parts, curved
  surface cut flat by the hull vertex bound), *inside* samples lie within the union (the
  collision surface runs outside: material added, e.g. cavities and concavities filled by
  convex hulls).
- **volume**: Monte Carlo over ``n_volume`` uniform points (fixed seed) in the bounding box of
  mesh and shapes: the union's volume, and for a watertight mesh (ray-test inside) the signed
  difference and the symmetric difference (added + missing), in % of the mesh volume, each with
  its Monte Carlo standard error. An open mesh has no inside, so it gets the union's volume only.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np

from mango_jax.objects.decompose import DecompositionConfig, convex_decomposition
from mango_jax.objects.mesh import ObjectMesh, load_object, surface_samples
from mango_jax.objects.primitives import PrimitiveConfig, substitute
from mango_jax.objects.shapes import hull_planes, is_primitive, union_signed_distance

FAIL_P95_MM = 2.0       # the bound on the p95 surface distance


@dataclasses.dataclass(frozen=True)
class FidelityConfig:
    """n_surface: mesh surface samples; n_volume: Monte Carlo points; seed: both samplings."""
    n_surface: int = 20000
    n_volume: int = 200000
    seed: int = 0


def _stats_mm(d: np.ndarray) -> dict:
    if len(d) == 0:
        return dict(mean=0.0, p95=0.0, max=0.0)
    d = 1e3 * np.abs(d)
    return dict(mean=round(float(d.mean()), 4), p95=round(float(np.percentile(d, 95)), 4),
                max=round(float(d.max()), 4))


def surface_distance(samples: np.ndarray, shapes) -> dict:
    """samples [N,3] on the mesh surface -> mean / p95 / max |distance| (mm) to the collision
    surface, and per side ('outside': samples outside the union, 'inside': within it) the
    fraction of all samples on it ('frac'), their mean / p95 / max, and the fraction of all
    samples on it farther than FAIL_P95_MM ('frac_over')."""
    sd = union_signed_distance(shapes, np.asarray(samples, np.float64))
    out = dict(_stats_mm(sd))
    for side, m in (("outside", sd > 0), ("inside", sd <= 0)):
        out[side] = dict(frac=round(float(m.mean()), 4), **_stats_mm(sd[m]),
                         frac_over=round(float((m & (np.abs(sd) > 1e-3 * FAIL_P95_MM)).mean()), 4))
    return out


def inside_union(shapes, points: np.ndarray) -> np.ndarray:
    """[N] bool: points [N,3] inside any shape (hulls: all face planes; primitives: analytic)."""
    inside = np.zeros(len(points), bool)
    for s in shapes:
        if is_primitive(s):
            inside |= s.signed_distance(points) <= 0
        else:
            n, d = hull_planes(s)
            inside |= (points @ n.T - d).max(1) <= 0
    return inside


def _bounds(mesh, shapes) -> np.ndarray:
    """[2,3] bounding box of the mesh and every shape."""
    b = np.stack([mesh.bounds] + [s.bounds() if is_primitive(s) else s.bounds for s in shapes])
    return np.stack([b[:, 0].min(0), b[:, 1].max(0)])


def volume_difference(obj: ObjectMesh, shapes, n: int = 200000, seed: int = 0) -> dict:
    """Monte Carlo volumes (``n`` uniform points in the joint bounding box, ``seed``): the union's
    volume (cm^3), the mesh's convex hull volume (exact; for an open mesh the only reference
    for a hollow or missing collision solid) and, for a watertight mesh, the mesh's (exact, cm^3), the signed difference
    (union - mesh) and the symmetric difference (added + missing), both in % of the mesh volume,
    with standard errors ('*_se')."""
    b = _bounds(obj.mesh, shapes)
    box = float(np.prod(b[1] - b[0]))
    pts = np.random.default_rng(seed).uniform(b[0], b[1], size=(n, 3))
    coll = inside_union(shapes, pts)
    se = lambda x: box * float(x.std()) / np.sqrt(n)
    out = dict(method=f"monte carlo, {n} points, seed {seed}",
               collision_cm3=round(1e6 * box * float(coll.mean()), 4),
               collision_cm3_se=round(1e6 * se(coll.astype(float)), 4),
               convex_hull_cm3=round(1e6 * float(obj.mesh.convex_hull.volume), 4))
    if not obj.mesh.is_watertight:
        return dict(out, watertight=False)
    inm = obj.mesh.contains(pts)
    v = float(obj.mesh.volume)
    diff, sym = coll.astype(float) - inm, (coll != inm).astype(float)
    pct = lambda x: round(100.0 * box * float(x) / v, 3)
    return dict(out, watertight=True, mesh_cm3=round(1e6 * v, 4),
                mesh_cm3_mc=round(1e6 * box * float(inm.mean()), 4),
                diff_pct=pct(diff.mean()), diff_pct_se=pct(se(diff) / box),
                sym_diff_pct=pct(sym.mean()), sym_diff_pct_se=pct(se(sym) / box))


def collision_shapes(obj: ObjectMesh, decomposition: DecompositionConfig | None = None,
                     primitives: PrimitiveConfig | None = None) -> tuple[list, list[dict]]:
    """(collision shapes, per-hull fit records or []) of an object: its decomposition's hulls
    (cached, :func:`convex_decomposition`), with primitive substitution if ``primitives``."""
    hulls = convex_decomposition(obj, decomposition or DecompositionConfig())
    if primitives is None:
        return hulls, []
    return substitute(obj, hulls, primitives)


def object_fidelity(name_or_obj, decomposition: DecompositionConfig | None = None,
                    primitives: PrimitiveConfig | None = None,
                    cfg: FidelityConfig = FidelityConfig()) -> dict:
    """One object's fidelity record (JSON-ready): shape counts, surface distance (mm), volume,
    the primitive fits (if ``primitives``) and the seconds it took."""
    t = time.perf_counter()
    obj = name_or_obj if isinstance(name_or_obj, ObjectMesh) else load_object(name_or_obj)
    shapes, fits = collision_shapes(obj, decomposition, primitives)
    samples = surface_samples(obj, cfg.n_surface, seed=cfg.seed)[0]
    kinds = [s.type if is_primitive(s) else "hull" for s in shapes]
    rec = dict(name=obj.name, watertight=bool(obj.mesh.is_watertight),
               n_hulls=len(convex_decomposition(obj, decomposition or DecompositionConfig())),
               n_shapes=len(shapes), shapes={k: kinds.count(k) for k in sorted(set(kinds))},
               surface=surface_distance(samples, shapes),
               volume=volume_difference(obj, shapes, cfg.n_volume, cfg.seed))
    if primitives is not None:
        rec["fits"] = fits
    rec["seconds"] = round(time.perf_counter() - t, 2)
    return rec
