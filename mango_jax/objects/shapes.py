"""Object collision shapes (host side, numpy): convex hulls and MuJoCo primitives, their exact
signed distances and the boundary of their union.

A collision shape is either a convex hull (``trimesh.Trimesh``, mesh frame) or a
:class:`CollisionPrimitive` (sphere, capsule, cylinder or box in MuJoCo's geom conventions).
Signed distances are negative inside. For a convex hull the distance is exact on both sides
(inside: the nearest face plane; outside: the nearest triangle); for a primitive it is analytic.
The union's signed distance is exact outside (the minimum over shapes) and, inside, is the
distance to the boundary of the union, measured on a boolean-union mesh (manifold3d) in which
primitives are tessellated to a chord error of at most ``TESSELLATION_TOL``.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import trimesh

PRIMITIVE_TYPES = ("sphere", "capsule", "cylinder", "box")
TESSELLATION_TOL = 5e-5        # m, chord error of tessellated primitives (union boundary only)


@dataclasses.dataclass(frozen=True)
class CollisionPrimitive:
    """A MuJoCo geom primitive in the object's mesh frame.

    type: 'sphere' | 'capsule' | 'cylinder' | 'box'; pos [3] m; quat [4] (w, x, y, z) of the
    geom frame; size [3] as MuJoCo's geom size: sphere (r, 0, 0), capsule (r, half-length of the
    segment along local z, 0), cylinder (r, half-height along local z, 0), box (half-extents).
    """
    type: str
    pos: tuple
    quat: tuple
    size: tuple

    def __post_init__(self):
        if self.type not in PRIMITIVE_TYPES:
            raise ValueError(f"primitive type {self.type!r}; valid: {PRIMITIVE_TYPES}")

    @classmethod
    def make(cls, type: str, pos, rot: np.ndarray, size) -> "CollisionPrimitive":
        """From a rotation matrix ``rot`` [3,3] (columns: the geom's axes in the mesh frame)."""
        q = np.zeros(4)
        import mujoco
        mujoco.mju_mat2Quat(q, np.asarray(rot, np.float64).ravel())
        s = tuple(float(x) for x in size) + (0.0,) * (3 - len(size))
        return cls(type, tuple(float(x) for x in pos), tuple(float(x) for x in q / np.linalg.norm(q)), s)

    @property
    def rot(self) -> np.ndarray:
        """[3,3] rotation, geom frame -> mesh frame."""
        import mujoco
        m = np.zeros(9)
        mujoco.mju_quat2Mat(m, np.asarray(self.quat, np.float64))
        return m.reshape(3, 3)

    def local(self, points: np.ndarray) -> np.ndarray:
        """points [N,3] (mesh frame) -> [N,3] in the geom frame."""
        return (np.asarray(points, np.float64) - np.asarray(self.pos)) @ self.rot

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Exact signed distance [N] (m, negative inside) of points [N,3]."""
        p = self.local(points)
        r, h = self.size[0], self.size[1]
        if self.type == "sphere":
            return np.linalg.norm(p, axis=1) - r
        if self.type == "capsule":
            q = p.copy()
            q[:, 2] -= np.clip(q[:, 2], -h, h)
            return np.linalg.norm(q, axis=1) - r
        if self.type == "cylinder":
            d = np.stack([np.linalg.norm(p[:, :2], axis=1) - r, np.abs(p[:, 2]) - h], 1)
            return np.minimum(d.max(1), 0.0) + np.linalg.norm(np.maximum(d, 0.0), axis=1)
        q = np.abs(p) - np.asarray(self.size)
        return np.minimum(q.max(1), 0.0) + np.linalg.norm(np.maximum(q, 0.0), axis=1)

    def bounds(self) -> np.ndarray:
        """[2,3] axis-aligned bounds (mesh frame; cylinders: of their bounding box)."""
        r, h = self.size[0], self.size[1]
        a = np.abs(self.rot)
        ext = {"sphere": np.full(3, r), "capsule": a[:, 2] * h + r,
               "cylinder": a @ np.array([r, r, h]), "box": a @ np.asarray(self.size)}[self.type]
        return np.stack([np.asarray(self.pos) - ext, np.asarray(self.pos) + ext])

    @property
    def volume(self) -> float:
        r, h = self.size[0], self.size[1]
        return float({"sphere": 4 / 3 * np.pi * r ** 3,
                      "capsule": 4 / 3 * np.pi * r ** 3 + 2 * h * np.pi * r ** 2,
                      "cylinder": 2 * h * np.pi * r ** 2,
                      "box": 8 * np.prod(self.size)}[self.type])

    def mesh(self, tol: float = TESSELLATION_TOL) -> trimesh.Trimesh:
        """Inscribed triangle mesh (mesh frame), chord error at most ``tol`` (box: exact)."""
        r, h = self.size[0], self.size[1]
        # a circle of n segments deviates r (1 - cos(pi / n)) ~ r pi^2 / (2 n^2) from its chords
        n = int(np.clip(np.ceil(np.pi * np.sqrt(r / (2 * tol))), 16, 256))
        # built at unit radius and scaled: trimesh merges the vertices of sub-mm ones
        if self.type == "sphere":
            sub = int(np.clip(np.ceil(np.log2(n / 5)), 1, 6))   # icosphere: 5 * 2^sub segments
            m = trimesh.creation.icosphere(subdivisions=sub, radius=1.0)
        elif self.type == "capsule":
            m = trimesh.creation.capsule(height=2 * h / r, radius=1.0, count=[n, n])
        elif self.type == "cylinder":
            m = trimesh.creation.cylinder(radius=1.0, height=2 * h / r, sections=n)
        else:
            m = trimesh.creation.box(extents=2 * np.asarray(self.size) / r)
        m.apply_scale(r)
        t = np.eye(4)
        t[:3, :3], t[:3, 3] = self.rot, self.pos
        m.apply_transform(t)
        return m

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "CollisionPrimitive":
        return cls(d["type"], tuple(d["pos"]), tuple(d["quat"]), tuple(d["size"]))


def is_primitive(shape) -> bool:
    return isinstance(shape, CollisionPrimitive)


def shape_mesh(shape) -> trimesh.Trimesh:
    """A shape as a triangle mesh (hulls as they are, primitives tessellated)."""
    return shape.mesh() if is_primitive(shape) else shape


def shape_volume(shape) -> float:
    return shape.volume if is_primitive(shape) else float(shape.volume)


# ----------------------------------------------------------------------------- distances

def triangle_distance(points: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """Unsigned distance [N] from points [N,3] to the nearest of triangles [T,3,3] (exact;
    Ericson's closest-point regions). Few triangles: every pair, as matrix products. Many: only
    the triangles that can beat the nearest vertex (k-d trees over their centroids, bucketed by
    size so each query radius stays tight)."""
    tris = np.asarray(tris, np.float64)
    o = tris.reshape(-1, 3).mean(0)           # centred: the expanded squares lose no digits
    points = np.asarray(points, np.float64) - o
    tris = tris - o
    if len(tris) <= DENSE_TRIANGLES or len(points) == 0:
        return _dense_distance(points, tris)
    return _pruned_distance(points, tris)


DENSE_TRIANGLES = 128


def _dense_distance(points, tris, chunk: int = 1_000_000):
    a, ab, ac = tris[:, 0], tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    k = dict(aab=(a * ab).sum(1), aac=(a * ac).sum(1), abab=(ab * ab).sum(1),
             abac=(ab * ac).sum(1), acac=(ac * ac).sum(1), aa=(a * a).sum(1))
    out = np.empty(len(points))
    step = max(1, chunk // len(tris))
    for s in range(0, len(points), step):
        p = points[s:s + step]
        pab, pac = p @ ab.T, p @ ac.T
        d1, d2 = pab - k["aab"], pac - k["aac"]                    # ab.(p-a), ac.(p-a)
        pa2 = (p * p).sum(1)[:, None] - 2 * (p @ a.T) + k["aa"]    # |p-a|^2
        d = _region_sq(d1, d2, pa2, k["abab"], k["abac"], k["acac"])
        out[s:s + step] = np.sqrt(np.maximum(d.min(1), 0.0))
    return out


def _pruned_distance(points, tris, chunk: int = 2_000_000):
    from scipy.spatial import cKDTree

    vert = tris.reshape(-1, 3)
    upper = cKDTree(vert).query(points)[0] * (1 + 1e-9) + 1e-12   # nearest vertex: an upper bound
    cen = tris.mean(1)
    rad = np.linalg.norm(tris - cen[:, None], axis=2).max(1)       # bounding sphere about centroid
    level = np.ceil(np.log2(np.maximum(rad, 1e-9))).astype(int)
    best = upper ** 2
    for lv in np.unique(level):
        ids = np.flatnonzero(level == lv)
        lists = cKDTree(cen[ids]).query_ball_point(points, upper + 2.0 ** lv)
        cnt = np.fromiter((len(x) for x in lists), int, len(lists))
        if not cnt.sum():
            continue
        pi = np.repeat(np.arange(len(points)), cnt)
        ti = ids[np.concatenate([x for x in lists if x]).astype(int)]
        for s in range(0, len(pi), chunk):
            pp, tt = pi[s:s + chunk], ti[s:s + chunk]
            p, a = points[pp], tris[tt, 0]
            ab, ac = tris[tt, 1] - a, tris[tt, 2] - a
            ap = p - a
            d = _region_sq((ab * ap).sum(1), (ac * ap).sum(1), (ap * ap).sum(1),
                           (ab * ab).sum(1), (ab * ac).sum(1), (ac * ac).sum(1))
            np.minimum.at(best, pp, d)
    return np.sqrt(np.maximum(best, 0.0))


def _region_sq(d1, d2, pa2, abab, abac, acac):
    """Squared distance from p to the triangle a + v ab + w ac (Ericson 5.1.5), elementwise.
    d1 = ab.(p-a), d2 = ac.(p-a), pa2 = |p-a|^2; the other dot products follow from them
    (p-b = p-a-ab, p-c = p-a-ac), so no [.,3] array is needed."""
    d3, d4 = d1 - abab, d2 - abac                     # ab.(p-b), ac.(p-b)
    d5, d6 = d1 - abac, d2 - acac                     # ab.(p-c), ac.(p-c)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    with np.errstate(invalid="ignore", divide="ignore"):
        den = 1.0 / (va + vb + vc)
        v, w = vb * den, vc * den                                    # interior
        eab = d1 / (d1 - d3)
        eac = d2 / (d2 - d6)
        ebc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
    # barycentric (v, w) of the closest point, region by region; Ericson tests A, B, AB, C, AC,
    # BC in turn, here in reverse so that the first test wins
    zero, one = np.zeros_like(v), np.ones_like(v)
    cond = [(va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0), (vb <= 0) & (d2 >= 0) & (d6 <= 0),
            (d6 >= 0) & (d5 <= d6), (vc <= 0) & (d1 >= 0) & (d3 <= 0), (d3 >= 0) & (d4 <= d3),
            (d1 <= 0) & (d2 <= 0)]
    vals = [(1 - ebc, ebc), (zero, eac), (zero, one), (eab, zero), (one, zero), (zero, zero)]
    for m, (vv, ww) in zip(cond, vals):
        v, w = np.where(m, vv, v), np.where(m, ww, w)
    d = pa2 - 2 * (v * d1 + w * d2) + v * v * abab + 2 * v * w * abac + w * w * acac
    return np.where(np.isnan(d), np.inf, d)     # degenerate (zero-area) triangles


def hull_planes(hull: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normals [F,3] and offsets [F] of a convex hull: inside is n . x <= d."""
    n = np.asarray(hull.face_normals, np.float64)
    return n, np.einsum("fk,fk->f", n, hull.triangles[:, 0])


def hull_signed_distance(hull: trimesh.Trimesh, points: np.ndarray) -> np.ndarray:
    """Exact signed distance [N] of points [N,3] to a convex hull (negative inside)."""
    n, d = hull_planes(hull)
    s = (np.asarray(points, np.float64) @ n.T - d).max(1)   # inside: distance to the nearest plane
    out = s > 0
    if out.any():                                            # outside: to the nearest triangle
        s[out] = triangle_distance(points[out], np.asarray(hull.triangles, np.float64))
    return s


def signed_distance(shape, points: np.ndarray) -> np.ndarray:
    """Exact signed distance [N] of points [N,3] to one collision shape."""
    if is_primitive(shape):
        return shape.signed_distance(points)
    return hull_signed_distance(shape, points)


def shape_distances(shapes, points: np.ndarray) -> np.ndarray:
    """[S, N] signed distances of points [N,3] to each shape, exact wherever the entry can be a
    point's smallest |distance| (so min and argmin of |.| over shapes are exact); elsewhere, for a
    hull the point is outside of, a lower bound (its farthest face plane) already larger than that
    smallest |distance|, which spares most point-triangle tests."""
    points = np.asarray(points, np.float64)
    sd, upper, hull_rows = [], [], []
    for s in shapes:
        if is_primitive(s):
            d = s.signed_distance(points)
            up = np.abs(d)
        else:
            n, off = hull_planes(s)
            d = (points @ n.T - off).max(1)      # exact inside; a lower bound outside
            vert = np.asarray(s.vertices, np.float64)
            near = np.sqrt(((points[:, None] - vert[None]) ** 2).sum(-1).min(1))
            up = np.where(d <= 0, -d, near)      # nearest vertex bounds the distance outside
            hull_rows.append(len(sd))
        sd.append(d)
        upper.append(up)
    sd, bound = np.stack(sd), np.stack(upper).min(0)
    for i in hull_rows:
        todo = (sd[i] > 0) & (sd[i] < bound)
        if todo.any():
            sd[i, todo] = triangle_distance(points[todo], np.asarray(shapes[i].triangles, np.float64))
    return sd


def union_mesh(shapes) -> trimesh.Trimesh:
    """Boolean union of the shapes (manifold3d; primitives tessellated, hulls exact)."""
    meshes = [shape_mesh(s) for s in shapes]
    bad = [i for i, m in enumerate(meshes) if not m.is_volume]
    if bad:
        raise ValueError(f"collision shapes {bad} are not closed volumes: {[shapes[i] for i in bad]}")
    if len(meshes) == 1:
        return meshes[0]
    return trimesh.boolean.union(meshes, engine="manifold")


def union_signed_distance(shapes, points: np.ndarray, per_shape: np.ndarray | None = None,
                          ) -> np.ndarray:
    """Signed distance [N] of points [N,3] to the boundary of the union of ``shapes``.

    Outside the union: the minimum over shapes (exact). Inside: minus the distance to the union's
    boundary (on :func:`union_mesh`), never less deep than the deepest single shape (where
    overlapping shapes make the union deeper than any one of them, only the mesh sees it).
    ``per_shape`` [S, N]: :func:`shape_distances` if already computed."""
    sd = shape_distances(shapes, points) if per_shape is None else per_shape
    out = sd.min(0)
    inside = out < 0
    if inside.any():
        u = union_mesh(shapes)
        depth = triangle_distance(points[inside], np.asarray(u.triangles, np.float64))
        out[inside] = -np.maximum(depth, -out[inside])
    return out
