"""Primitive substitution (host side, numpy): a convex hull of the decomposition that a sphere,
capsule, cylinder or box fits well becomes that primitive (exact, and cheaper to collide than a
32-vertex hull in MuJoCo C and MJX).

Candidates per hull (``candidates``) are bounding primitives of the hull's vertices about a few
axes (the hull's principal axes of inertia, its oriented bounding box's) plus a least-squares
sphere through the object's surface near the hull; the closest of each type, if promising, is
refined by least squares onto that surface (``refine``). Each
candidate's fit error (``fit_error``, m) is the largest of

- surface: p95 of |distance| from the object's surface samples nearest this hull (the part of
  the true surface the hull stands for) to the primitive's surface;
- protrusion: the largest depth at which the primitive holds any surface sample, beyond the
  depth the whole decomposition already holds it at (a primitive must not stick out of the
  object, nor fill a cavity, more than the hulls do);
- uncover: p95 of how far outside the primitive the samples fall that only this hull covered
  (surface the hull held inside the collision solid stays there; not the hull's vertices,
  which CoACD's remeshing of open meshes leaves up to a voxel off the true surface);

and, for the candidates within tolerance on those (best first, until one passes):

- excess: the largest distance of the primitive's surface, where it lies outside the hulls, to
  the nearer of the hulls and the object's surface (a primitive must not reach into free space
  where no surface sample lies, as a huge capsule whose side matches one flat face would).

Whole-object candidates (the same construction on the hull of all hulls and all samples: a ball,
a can, a box cut into pieces) are kept only if they fit the whole surface (surface and protrusion
terms over all samples within tolerance); such an object primitive is preferred for any hull
whose terms it meets, with no excess test (where it leaves the hulls, an open mesh lacks
surface, not the object). Otherwise the candidate of smallest error replaces the hull when its
error and excess are at most ``PrimitiveConfig.tolerance``. Candidates below ``MIN_SIZE`` in any
dimension are not tried. Shapes that then lie inside another one are dropped.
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
MIN_SIZE = 2e-4          # m: smallest radius / half-extent tried (slivers are no primitive)
REFINE_WITHIN = 5.0      # refine a type's best candidate when its error < this x tolerance
N_EXCESS = 2000          # samples of a candidate's surface for the excess term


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
    """Candidate axes [3] of a hull: its principal axes of inertia and its oriented bounding
    box's (near-duplicates removed; refinement corrects a slightly wrong axis)."""
    axes = list(np.asarray(hull.principal_inertia_vectors))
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
    surface = q95(np.abs(prim.signed_distance(near)))
    protrusion = float(np.max(np.maximum(-prim.signed_distance(samples) - depth, 0.0)))
    uncover = q95(np.maximum(prim.signed_distance(only), 0.0))
    return dict(surface=surface, protrusion=protrusion, uncover=uncover,
                error=max(surface, protrusion, uncover))


def excess(prim: CollisionPrimitive, hulls: list, mesh: trimesh.Trimesh, tol: float) -> float:
    """Largest distance (m) from the primitive's surface outside the hulls to the nearer of the
    hulls and the mesh surface (``N_EXCESS`` area-uniform samples of its tessellation, seed 0);
    once a sample beyond ``tol`` is found, that sample's distance (the test is against tol)."""
    from mango_jax.objects.shapes import triangle_distance

    pts = np.asarray(trimesh.sample.sample_surface(prim.mesh(), N_EXCESS, seed=0)[0], np.float64)
    off = shape_distances(hulls, pts).min(0)           # > 0: outside the hulls, exact
    far = np.argsort(-off)[:int((off > tol).sum())]     # only these can exceed tol
    worst = float(np.clip(off, 0.0, tol).max())
    tris = np.asarray(mesh.triangles)
    for s in range(0, len(far), 64):                    # farthest first: a miss shows early
        k = far[s:s + 64]
        d = np.minimum(off[k], triangle_distance(pts[k], tris))
        if d.max() > tol:
            return float(d.max())
        worst = max(worst, float(d.max()))
    return worst


def _usable(c: CollisionPrimitive) -> bool:
    used = {"sphere": 1, "capsule": 2, "cylinder": 2, "box": 3}[c.type]
    return bool(np.all(np.isfinite(c.size)) and min(c.size[:used]) >= MIN_SIZE)


def substitute(obj: ObjectMesh, hulls: list, cfg: PrimitiveConfig = PrimitiveConfig(),
               ) -> tuple[list, list[dict]]:
    """The decomposition ``hulls`` with each well-fitted hull replaced by its primitive and
    redundant shapes dropped -> (shapes: trimesh hulls and CollisionPrimitives, one record per
    hull: its chosen 'type' ('hull' if none fits) and 'primitive', the terms of the best
    candidate ('best', 'error', 'surface', 'protrusion', 'uncover'; 'excess' where computed),
    'hull_surface' (the hull's own surface term), 'dropped' if it lies inside another shape)."""
    cfg.validate()
    samples = surface_samples(obj, cfg.n_samples, seed=cfg.seed)[0].astype(np.float64)
    per = shape_distances(hulls, samples)                              # [H, N]
    depth = np.maximum(-union_signed_distance(hulls, samples, per), 0.0)
    owner = np.abs(per).argmin(0)
    shared = _object_primitives(hulls, samples, depth, cfg)
    excess_of = {}                         # primitive -> excess (shared ones recur per hull)
    shapes, records = [], []
    for i, h in enumerate(hulls):
        near = samples[owner == i]
        # covered by hull i alone (inside decisions are exact; lower bounds > 0 are outside)
        only = samples[(per[i] <= 0) & (np.delete(per, i, 0) > 0).all(0)]
        rec = dict(hull=i, type="hull", n_near=int(len(near)),
                   hull_surface=float(np.percentile(np.abs(per[i, owner == i]), 95)) if len(near) else 0.0)
        err = lambda c: fit_error(c, near, samples, depth, only)
        fits = [(c, e, False) for c, e in _hull_fits(h, near, err, cfg)]
        fits += [(c, err(c), True) for c in shared]
        # a whole-object primitive within tolerance wins over a closer local one: one geom
        # can then stand for several hulls (the rest are dropped as contained)
        fits.sort(key=lambda f: (not (f[2] and f[1]["error"] <= cfg.tolerance), f[1]["error"]))
        if fits:
            rec.update(best=fits[0][0].type, **fits[0][1])
        for c, e, is_whole in fits:
            if e["error"] > cfg.tolerance:
                continue
            if is_whole:
                rec.update(type=c.type, primitive=c.to_dict(), best=c.type, **e, whole=True)
                break
            if c not in excess_of:
                excess_of[c] = excess(c, hulls, obj.mesh, cfg.tolerance)
            if excess_of[c] <= cfg.tolerance:
                rec.update(type=c.type, primitive=c.to_dict(), best=c.type, **e, excess=excess_of[c])
                break
        shapes.append(CollisionPrimitive.from_dict(rec["primitive"]) if rec["type"] != "hull" else h)
        records.append(rec)
    keep = drop_contained(shapes)
    for i, rec in enumerate(records):
        rec["dropped"] = i not in keep
    return [shapes[i] for i in keep], records


def _object_primitives(hulls: list, samples: np.ndarray, depth: np.ndarray,
                       cfg: PrimitiveConfig) -> list[CollisionPrimitive]:
    """Whole-object candidates (on the hull of all hulls) that fit every sample: surface and
    protrusion terms over all of them within tolerance."""
    whole = trimesh.convex.convex_hull(np.concatenate([h.vertices for h in hulls]))
    p95 = lambda c: float(np.percentile(np.abs(c.signed_distance(samples)), 95))
    close = [c for c in candidates(whole, samples, cfg.types)
             if _usable(c) and p95(c) < REFINE_WITHIN * cfg.tolerance]
    return [c for c in close + _refined(close, samples) if _usable(c)
            and fit_error(c, samples, samples, depth, samples[:0])["error"] <= cfg.tolerance]


def _hull_fits(hull, near: np.ndarray, err, cfg: PrimitiveConfig) -> list[tuple]:
    """(candidate, fit_error terms) of one hull's candidates, plus each type's closest one
    refined onto ``near`` where it is within REFINE_WITHIN tolerances. err: candidate -> terms."""
    fits = [(c, err(c)) for c in candidates(hull, near, cfg.types) if _usable(c)]
    best = {}
    for c, e in fits:
        if c.type not in best or e["error"] < best[c.type][1]["error"]:
            best[c.type] = (c, e)
    promising = [c for c, e in best.values() if e["error"] < REFINE_WITHIN * cfg.tolerance]
    return fits + [(c, err(c)) for c in _refined(promising, near) if _usable(c)]


def refine(prim: CollisionPrimitive, points: np.ndarray, scale: float = 5e-4,
           max_points: int = 1000) -> CollisionPrimitive:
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
                            f_scale=scale, max_nfev=30, diff_step=1e-6, tr_solver="lsmr")
    except ValueError:  # degenerate start (a zero size); keep the bounding primitive
        return prim
    return make(sol.x)


def _refined(cands: list[CollisionPrimitive], points: np.ndarray) -> list[CollisionPrimitive]:
    """Each candidate refined onto points [M,3] (:func:`refine`; none for fewer than 10)."""
    return [refine(c, points) for c in cands] if len(points) >= 10 else []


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


