"""Primitive substitution (host side, numpy): a convex hull of the decomposition that a sphere,
capsule, cylinder or box fits well becomes that primitive (exact, and cheaper to collide than a
32-vertex hull in MuJoCo C and MJX).

Candidates per hull (``candidates``) are bounding primitives of the hull's vertices about a few
axes (the minimum bounding cylinder's, the hull's principal axes of inertia, its oriented
bounding box's) plus a least-squares sphere through the object's surface near the hull. Each
candidate's fit error (``fit_error``, m) is the largest of

- surface: p95 of |distance| from the object's surface samples nearest this hull (the part of
  the true surface the hull stands for) to the primitive's surface;
- protrusion: the largest depth at which the primitive holds any surface sample, beyond the
  depth the whole decomposition already holds it at (a primitive must not stick out of the
  object, nor fill a cavity, more than the hulls do);
- uncover: p95 of how far outside the primitive the samples fall that only this hull covered
  (surface the hull held inside the collision solid stays there; not the hull's vertices,
  which CoACD's remeshing of open meshes leaves up to a voxel off the true surface).

The candidate of smallest error replaces the hull when that error is at most
``PrimitiveConfig.tolerance``. Shapes that then lie inside another one are dropped.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import trimesh

from mango_jax.objects.mesh import ObjectMesh, surface_samples
from mango_jax.objects.shapes import (PRIMITIVE_TYPES, CollisionPrimitive,
                                      shape_distances, shape_mesh, shape_volume, signed_distance,
                                      union_signed_distance)

CONTAINED_SLACK = 1e-5   # m: a shape whose vertices lie this close inside another is redundant


@dataclasses.dataclass(frozen=True)
class PrimitiveConfig:
    """Primitive substitution settings (off unless a PrimitiveConfig is passed).

    tolerance: m; a hull becomes its best primitive when the fit error is at most this.
    types: the primitive types tried (subset of sphere, capsule, cylinder, box).
    n_samples, seed: the object's surface samples the fit is judged on (seed 1: independent of
    the samples ``objects.fidelity`` measures with, seed 0).
    """
    tolerance: float = 1e-3
    types: tuple[str, ...] = PRIMITIVE_TYPES
    n_samples: int = 20000
    seed: int = 1

    def validate(self) -> "PrimitiveConfig":
        bad = [t for t in self.types if t not in PRIMITIVE_TYPES]
        if bad:
            raise ValueError(f"PrimitiveConfig.types {bad} unknown; valid: {PRIMITIVE_TYPES}")
        if not self.tolerance > 0 or self.n_samples < 1:
            raise ValueError("PrimitiveConfig.tolerance must be > 0 and n_samples >= 1")
        return self


# ----------------------------------------------------------------------------- candidates

def _frame(axis: np.ndarray) -> np.ndarray:
    """[3,3] rotation whose third column is the unit ``axis``."""
    z = axis / np.linalg.norm(axis)
    x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], 1)


def _axes(hull: trimesh.Trimesh) -> list[np.ndarray]:
    """Candidate axes [3] of a hull: the minimum bounding cylinder's, the principal axes of
    inertia and the oriented bounding box's (near-duplicates removed)."""
    axes = []
    try:
        axes.append(np.asarray(trimesh.bounds.minimum_cylinder(hull)["transform"])[:3, 2])
    except Exception:  # its optimiser can fail on slivers; the other axes remain
        pass
    axes += list(np.asarray(hull.principal_inertia_vectors))
    axes += list(np.asarray(hull.bounding_box_oriented.primitive.transform)[:3, :3].T)
    out = []
    for a in axes:
        a = a / np.linalg.norm(a)
        if all(abs(a @ b) < 0.9999 for b in out):
            out.append(a)
    return out


def _circle(points2: np.ndarray) -> tuple[np.ndarray, float]:
    """Minimum enclosing circle (centre [2], radius) of points [M,2]."""
    c, r = trimesh.nsphere.minimum_nsphere(points2)
    return np.asarray(c, np.float64), float(r)


def _about_axis(vert: np.ndarray, axis: np.ndarray, types) -> list[CollisionPrimitive]:
    """Bounding cylinder and capsule of vertices [V,3] about ``axis`` (each encloses them all)."""
    rot = _frame(axis)
    loc = vert @ rot                                  # [V,3], axis = local z
    c2, r = _circle(loc[:, :2])
    t = loc[:, 2]
    out = []
    centre = lambda z: rot @ np.array([c2[0], c2[1], z])
    if "cylinder" in types:
        out.append(CollisionPrimitive.make("cylinder", centre(0.5 * (t.max() + t.min())), rot,
                                           [r, 0.5 * (t.max() - t.min())]))
    if "capsule" in types:
        # the shortest segment on the axis line whose r-neighbourhood holds every vertex
        rho = np.linalg.norm(loc[:, :2] - c2, axis=1)
        s = np.sqrt(np.maximum(r * r - rho * rho, 0.0))
        lo, hi = (t - s).max(), (t + s).min()         # segment [hi, lo] when hi <= lo
        if hi < lo:
            out.append(CollisionPrimitive.make("capsule", centre(0.5 * (lo + hi)), rot,
                                               [r, 0.5 * (lo - hi)]))
    return out


def _lsq_sphere(points: np.ndarray) -> tuple[np.ndarray, float] | None:
    """Algebraic least-squares sphere (centre [3], radius) through points [M,3]."""
    if len(points) < 10:
        return None
    a = np.concatenate([2 * points, np.ones((len(points), 1))], 1)
    sol, *_ = np.linalg.lstsq(a, (points ** 2).sum(1), rcond=None)
    c = sol[:3]
    r2 = sol[3] + c @ c
    return (c, float(np.sqrt(r2))) if r2 > 0 else None


def candidates(hull: trimesh.Trimesh, near: np.ndarray,
               types=PRIMITIVE_TYPES) -> list[CollisionPrimitive]:
    """Candidate primitives of one convex hull; ``near`` [M,3]: the object's surface samples
    it stands for (for the least-squares sphere). Also used with the hull of all hulls and all
    samples: one primitive for the whole object (a ball, a can, a box cut into pieces)."""
    vert = np.asarray(hull.vertices, np.float64)
    out = []
    if "sphere" in types:
        c, r = trimesh.nsphere.minimum_nsphere(vert)
        out.append(CollisionPrimitive.make("sphere", c, np.eye(3), [r]))
        fit = _lsq_sphere(near)
        if fit is not None:
            out.append(CollisionPrimitive.make("sphere", fit[0], np.eye(3), [fit[1]]))
    for axis in _axes(hull):
        out += _about_axis(vert, axis, types)
    if "box" in types:
        obb = hull.bounding_box_oriented.primitive
        tf = np.asarray(obb.transform)
        out.append(CollisionPrimitive.make("box", tf[:3, 3], tf[:3, :3], 0.5 * np.asarray(obb.extents)))
    return out


# ----------------------------------------------------------------------------- fitting

def fit_error(prim: CollisionPrimitive, near: np.ndarray, samples: np.ndarray,
              depth: np.ndarray, only: np.ndarray) -> dict:
    """Fit error terms (m) of ``prim`` standing in for a hull (see the module docstring).
    near [M,3]: samples nearest the hull; samples [N,3]: all surface samples; depth [N]: their
    depth inside the decomposition's union (>= 0; 0 outside); only [K,3]: the samples no other
    hull covers."""
    q95 = lambda x: float(np.percentile(x, 95)) if len(x) else 0.0
    sd = prim.signed_distance(samples)
    surface = q95(np.abs(prim.signed_distance(near)))
    protrusion = float(np.max(np.maximum(-sd - depth, 0.0)))
    uncover = q95(np.maximum(prim.signed_distance(only), 0.0))
    return dict(surface=surface, protrusion=protrusion, uncover=uncover,
                error=max(surface, protrusion, uncover))


def substitute(obj: ObjectMesh, hulls: list, cfg: PrimitiveConfig = PrimitiveConfig(),
               ) -> tuple[list, list[dict]]:
    """The decomposition ``hulls`` with each well-fitted hull replaced by its primitive and
    redundant shapes dropped -> (shapes: trimesh hulls and CollisionPrimitives, one record per
    hull: its chosen 'type' ('hull' if none fits), 'error' and terms of the best candidate,
    'hull_surface' (the hull's own surface term), 'dropped' if it lies inside another shape)."""
    cfg.validate()
    samples = surface_samples(obj, cfg.n_samples, seed=cfg.seed)[0].astype(np.float64)
    per = shape_distances(hulls, samples)                              # [H, N]
    depth = np.maximum(-union_signed_distance(hulls, samples, per), 0.0)
    owner = np.abs(per).argmin(0)
    whole = trimesh.convex.convex_hull(np.concatenate([h.vertices for h in hulls]))
    shared = _with_refined(candidates(whole, samples, cfg.types), samples)   # whole object
    shapes, records = [], []
    for i, h in enumerate(hulls):
        near = samples[owner == i]
        # covered by hull i alone (inside decisions are exact; lower bounds > 0 are outside)
        only = samples[(per[i] <= 0) & (np.delete(per, i, 0) > 0).all(0)]
        rec = dict(hull=i, type="hull", hull_surface=float(np.percentile(np.abs(per[i, owner == i]), 95))
                   if len(near) else 0.0, n_near=int(len(near)))
        local = _with_refined(candidates(h, near, cfg.types), near)
        fits = [(c, fit_error(c, near, samples, depth, only), is_whole)
                for cs, is_whole in ((local, False), (shared, True)) for c in cs]
        # a whole-object primitive within tolerance wins over a closer local one: one geom
        # can then stand for several hulls (the rest are dropped as contained)
        rank = lambda f: (not (f[2] and f[1]["error"] <= cfg.tolerance), f[1]["error"])
        best, best_err, _ = min(fits, key=rank) if fits else (None, None, None)
        if best is not None:
            rec.update(best=best.type, **best_err)
            if best_err["error"] <= cfg.tolerance:
                rec["type"] = best.type
                rec["primitive"] = best.to_dict()
        shapes.append(best if rec["type"] != "hull" else h)
        records.append(rec)
    keep = drop_contained(shapes)
    for i, rec in enumerate(records):
        rec["dropped"] = i not in keep
    return [shapes[i] for i in keep], records


def refine(prim: CollisionPrimitive, points: np.ndarray, scale: float = 5e-4,
           max_points: int = 2000) -> CollisionPrimitive:
    """``prim`` moved, turned and resized to the least-squares fit of its signed distance to
    points [M,3] (robust soft-L1 loss at ``scale`` m, so outliers such as the cut faces of a part
    pull little; at most ``max_points`` of them, a fixed subset)."""
    from scipy.optimize import least_squares
    from scipy.spatial.transform import Rotation

    if len(points) > max_points:
        points = points[np.random.default_rng(0).choice(len(points), max_points, replace=False)]
    n_size = {"sphere": 1, "capsule": 2, "cylinder": 2, "box": 3}[prim.type]
    turn = prim.type != "sphere"
    rot0 = prim.rot

    def make(x):
        rot = Rotation.from_rotvec(x[3:6]).as_matrix() @ rot0 if turn else rot0
        return CollisionPrimitive.make(prim.type, x[:3], rot, np.abs(x[6 if turn else 3:]))

    x0 = np.concatenate([prim.pos, np.zeros(3) if turn else [], prim.size[:n_size]])
    try:
        sol = least_squares(lambda x: make(x).signed_distance(points), x0, loss="soft_l1",
                            f_scale=scale, max_nfev=40, diff_step=1e-6, tr_solver="lsmr")
    except ValueError:  # degenerate start (a zero size); keep the bounding primitive
        return prim
    return make(sol.x)


def _with_refined(cands: list[CollisionPrimitive], points: np.ndarray) -> list[CollisionPrimitive]:
    """``cands`` plus, for each type, its closest candidate (mean |distance| to points [M,3])
    refined onto the points (:func:`refine`)."""
    if len(points) < 10:
        return cands
    best = {}
    for c in cands:
        e = float(np.abs(c.signed_distance(points)).mean())
        if c.type not in best or e < best[c.type][0]:
            best[c.type] = (e, c)
    return cands + [refine(c, points) for _, c in best.values()]


def drop_contained(shapes: list) -> list[int]:
    """Indices of the shapes to keep: a shape whose vertices (a primitive's: its tessellation's)
    all lie inside another kept shape adds nothing (both are convex). Larger shapes go first."""
    order = sorted(range(len(shapes)), key=lambda i: -shape_volume(shapes[i]))
    keep = []
    for i in order:
        v = np.asarray(shape_mesh(shapes[i]).vertices, np.float64)
        if not any(signed_distance(shapes[k], v).max() <= CONTAINED_SLACK for k in keep):
            keep.append(i)
    return sorted(keep)


