"""Hand-agnostic grasp synthesis by annealed energy minimisation (DexGraspNet style).

The energy of a grasp ``q`` [Q] with contact keypoints ``c`` [n_contacts] (indices into the
hand's contact candidates) is, after Wang et al. 2023 (DexGraspNet) and Liu et al. 2021::

    E = E_fc + w_dis E_dis + w_pen E_pen + w_spen E_spen + w_joints E_joints

* ``E_fc``: differentiable force closure, ``|| G n ||^2`` with ``G = [I; [x_i]x]`` over the
  contacts ``x_i`` (relative to the object centre) and the object's inward surface normals ``n_i``
  there: zero when the unit contact forces along the normals balance in force and torque.
* ``E_dis``: sum of |signed distance| of the contact keypoints to the object surface (metres).
* ``E_pen``: object surface points inside the hand's collision primitives (the geometry the
  simulator collides with) plus hand keypoints inside the object, summed depths (metres); with
  ``n_primitive_points > 0`` also points on every primitive's surface inside the object.
* ``E_spen``: self-penetration, keypoints of non-adjacent links closer than a margin.
* ``E_joints``: joint-limit violation (radians).

Optimiser (one ``lax.scan`` inside one jit, ``vmap`` over grasps): DexGraspNet's annealing.
Each step takes an RMSProp-normalised gradient step (every coordinate moves by about ``s``,
with ``s`` proportional to the temperature), resamples each contact with probability
``switch_prob`` and accepts the proposal by the Metropolis rule at temperature
``T = T0 * decay^(t // decay_every)``. No Langevin noise is added (as in DexGraspNet's code);
the randomness is in the initialisation and the contact switching.

Everything hand-specific is derived from the hand model (:func:`hand_geometry`), never from its
name: contact candidates are keypoints whose outward normal faces the *grasp centre* (the
centroid of the fingertip keypoints, fingertips = keypoints on leaf bodies of the kinematic tree,
at the mid-range pose) within the fingers' reach of it; the palm approach axis is from the
root-body keypoint nearest that centre to the centre. Object geometry (:func:`object_geometry`)
is a signed-distance grid built on the host from surface samples (sign from the convex
decomposition the simulator uses) plus a fixed set of surface points: fixed-size arrays, so one compile serves every object of a hand.
"""
from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct
from scipy.spatial import cKDTree

from mango_jax.hands import kinematics
from mango_jax.rotations import axis_angle, euler_xyz, rotation_between

# MuJoCo geom type ids of the primitives the hand converter fits.
_SPHERE, _CAPSULE, _CYLINDER, _BOX = (int(mujoco.mjtGeom.mjGEOM_SPHERE), int(mujoco.mjtGeom.mjGEOM_CAPSULE),
                                      int(mujoco.mjtGeom.mjGEOM_CYLINDER), int(mujoco.mjtGeom.mjGEOM_BOX))
_COLLISION_GROUP = 3  # hands.COLLISION_GROUP (not imported: hands imports heavy converter code)


@dataclasses.dataclass(frozen=True)
class SynthConfig:
    """One setting for every hand (benchmark rule). Lengths in metres, angles in radians."""
    n_iter: int = 3000                # annealing steps
    n_contacts: int = 4               # contact keypoints per grasp
    # Every contact on its own link: two contacts on one link (or the same keypoint twice)
    # satisfy E_fc with fewer real contacts than n_contacts.
    distinct_links: bool = False
    step_size: float = 0.005          # normalised step at T0 (DexGraspNet)
    temp_start: float = 18.0          # T0 (DexGraspNet)
    temp_decay: float = 0.95
    decay_every: int = 30             # DexGraspNet: 50 of 6000 steps; T ends at 0.1 here
    ema_decay: float = 0.98           # RMSProp decay of the squared gradient
    switch_prob: float = 0.25         # per contact and step (DexGraspNet 0.5 with 2x the steps)
    w_dis: float = 100.0
    w_pen: float = 100.0
    w_spen: float = 10.0
    w_joints: float = 1.0
    spen_margin: float = 0.01         # keypoints of non-adjacent links keep this apart
    candidate_cos: float = 0.3        # normal within ~73 deg of the direction to the grasp centre
    ref_close: float = 0.5            # reference pose for candidates: open + ref_close * (mid - open)
    # initialisation
    init_dist: tuple[float, float] = (0.01, 0.05)    # palm point beyond the object's support plane
    init_close: tuple[float, float] = (0.0, 0.5)     # joints: open pose + u * (mid - open)
    init_joint_noise: float = 0.05                   # fraction of each joint's range (std)
    init_tilt: float = 0.2                           # std of a random tilt of the approach (rad)
    # object geometry
    grid_res: int = 80                # signed-distance grid, grid_res^3 nodes (cube)
    grid_margin: float = 0.03
    n_sdf_samples: int = 30000        # surface samples the grid is built from
    n_object_points: int = 1024       # surface points tested against the hand primitives
    # Surface the distances are measured to: "hulls" = the outer surface of the convex
    # decomposition the simulator collides with; "mesh" = the object mesh. The hulls lie up to
    # several mm outside the mesh in concave regions, so grasps made against the mesh penetrate
    # the simulated object there (2-5 mm on shadowhand's fingertips and palm, measured).
    object_surface: str = "mesh"
    # Points on each hand collision primitive tested against the object SDF (0 = off): catches
    # primitives that sink between object points and keypoints (sparse on small links).
    n_primitive_points: int = 0


# ----------------------------------------------------------------------------- object side

@struct.dataclass
class ObjectGeometry:
    """Object arrays for the energies, object frame, metres.

    grid [R,R,R] signed distance (negative inside) at nodes ``origin + voxel * (i, j, k)``;
    origin [3]; voxel []; points [P,3] surface samples; centre [3] surface centroid.
    """
    grid: jax.Array
    origin: jax.Array
    voxel: jax.Array
    points: jax.Array
    centre: jax.Array


def hull_planes(hulls) -> list[tuple[np.ndarray, np.ndarray]]:
    """Outward face planes (normals [F,3], offsets [F]) of convex pieces (trimesh meshes)."""
    out = []
    for h in hulls:
        v = np.asarray(h.vertices, np.float64)
        f = np.asarray(h.faces)
        n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-15)
        off = np.einsum("fj,fj->f", n, v[f[:, 0]])
        if np.mean(v @ n.T - off[None] <= 1e-9) < 0.99:   # inward-wound hull: flip
            n, off = -n, -off
        out.append((n, off))
    return out


def hull_surface_points(hulls, n: int, seed: int = 0) -> np.ndarray:
    """n [n,3] area-uniform samples of the outer surface of a union of convex hulls (trimesh
    meshes): samples of every hull's faces that lie inside no other hull."""
    import trimesh
    planes = hull_planes(hulls)
    area = np.array([h.area for h in hulls])
    rng = np.random.default_rng(seed)
    out, m = [], 2 * n
    while sum(len(o) for o in out) < n:
        counts = rng.multinomial(m, area / area.sum())
        for i, (h, c) in enumerate(zip(hulls, counts)):
            if not c:
                continue
            p, _ = trimesh.sample.sample_surface(h, int(c), seed=int(rng.integers(1 << 31)))
            inside = np.zeros(len(p), bool)
            for j, (nj, off) in enumerate(planes):
                if j != i:
                    inside |= np.all(p @ nj.T < off[None] - 1e-6, axis=1)
            out.append(p[~inside])
    pts = np.concatenate(out)
    return pts[rng.permutation(len(pts))[:n]]


def object_geometry(points: np.ndarray, hulls, cfg: SynthConfig = SynthConfig(),
                    seed: int = 0) -> ObjectGeometry:
    """Build the object's arrays on the host.

    points [N,3] area-uniform surface samples (N >= cfg.n_object_points, ideally
    ``cfg.n_sdf_samples``); hulls: the object's convex decomposition (trimesh pieces, the
    geometry the simulator collides with). |distance| = to the nearest surface sample; sign =
    inside any hull. Mesh normals are not trusted for the sign: repaired meshes with cracks or
    filled holes can carry flipped patches, and one flipped patch would turn the far field
    "inside".
    """
    points = np.asarray(points, np.float64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"object_geometry: points must be [N,3], got {points.shape}")
    if len(points) < cfg.n_object_points or not np.isfinite(points).all():
        raise ValueError(f"object_geometry: need >= {cfg.n_object_points} finite surface samples, "
                         f"got {len(points)}")
    planes = hull_planes(hulls)
    if not planes:
        raise ValueError("object_geometry: no convex hulls given; pass "
                         "objects.convex_decomposition(obj)")
    r = cfg.grid_res
    lo = points.min(0) - cfg.grid_margin
    hi = points.max(0) + cfg.grid_margin
    voxel = float((hi - lo).max() / (r - 1))
    lo = 0.5 * (lo + hi) - 0.5 * voxel * (r - 1)   # centre the cube on the object's box
    ax = lo[None] + voxel * np.arange(r)[:, None]
    nodes = np.stack(np.meshgrid(ax[:, 0], ax[:, 1], ax[:, 2], indexing="ij"), -1).reshape(-1, 3)
    d, _ = cKDTree(points).query(nodes, k=1, workers=-1)
    inside = np.zeros(len(nodes), bool)
    for n, off in planes:
        inside |= np.all(nodes @ n.T <= off[None], axis=1)
    grid = np.where(inside, -d, d).reshape(r, r, r)
    rng = np.random.default_rng(seed)
    sel = rng.choice(len(points), cfg.n_object_points, replace=False)
    return ObjectGeometry(grid=jnp.asarray(grid, jnp.float32), origin=jnp.asarray(lo, jnp.float32),
                          voxel=jnp.asarray(voxel, jnp.float32),
                          points=jnp.asarray(points[sel], jnp.float32),
                          centre=jnp.asarray(points.mean(0), jnp.float32))


def stack_objects(geoms: list[ObjectGeometry]) -> ObjectGeometry:
    """Stack geometries of several objects along a new leading axis [O, ...]."""
    return jax.tree_util.tree_map(lambda *a: jnp.stack(a), *geoms)


def sdf(og: ObjectGeometry, x: jax.Array) -> jax.Array:
    """Signed distance of points x [...,3] to the object (metres, negative inside).

    Trilinear in the grid; outside the grid, distance to the clamped point is added.
    """
    r = og.grid.shape[0]
    u = (x - og.origin) / og.voxel
    uc = jnp.clip(u, 0.0, r - 1.0)
    outside = _norm((u - uc) * og.voxel) - 1e-6
    i0 = jnp.clip(jnp.floor(uc), 0, r - 2).astype(jnp.int32)
    f = uc - i0
    val = 0.0
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                w = ((f[..., 0] if dx else 1 - f[..., 0]) * (f[..., 1] if dy else 1 - f[..., 1])
                     * (f[..., 2] if dz else 1 - f[..., 2]))
                val = val + w * og.grid[i0[..., 0] + dx, i0[..., 1] + dy, i0[..., 2] + dz]
    return val + outside


def sdf_normal(og: ObjectGeometry, x: jax.Array) -> jax.Array:
    """Outward unit normal at points x [...,3] -> [...,3]: central differences of the SDF over
    one voxel (smoother than the piecewise-linear gradient, and no second derivatives)."""
    h = og.voxel * jnp.eye(3)
    g = jnp.stack([sdf(og, x + h[i]) - sdf(og, x - h[i]) for i in range(3)], -1)
    return g / jnp.sqrt(jnp.sum(g * g, -1, keepdims=True) + 1e-12)


def _norm(v: jax.Array) -> jax.Array:
    """Euclidean norm over the last axis with a finite gradient at 0."""
    return jnp.sqrt(jnp.sum(v * v, -1) + 1e-12)


# ----------------------------------------------------------------------------- hand side

@struct.dataclass
class HandGeometry:
    """Arrays derived from a hand model for the energies and the initialisation.

    candidates [C] int32 keypoint indices allowed as contacts; cand_body [C] int32 their links;
    geom_body [Gh] int32,
    geom_type [Gh] int32, geom_size [Gh,3], geom_pos [Gh,3], geom_mat [Gh,3,3] collision
    primitives in body frames; prim_points [Gh,S,3] points on each primitive's surface in its
    body frame (S = n_primitive_points, may be 0); spen_thr [K,K] per-pair self-penetration margin (0 = ignored);
    palm_point [3], approach [3] (unit) in the root body frame; q_open [Q], q_mid [Q];
    q_lower [Q], q_upper [Q] joint bounds of the feasible set (hands.handmodel.feasible_bounds;
    wrist entries unused); type_groups (static) the
    primitive indices of each geom type present, ((type, (i, ...)), ...), so the energy evaluates
    only the distance function each primitive needs.
    """
    candidates: jax.Array
    cand_body: jax.Array
    geom_body: jax.Array
    geom_type: jax.Array
    geom_size: jax.Array
    geom_pos: jax.Array
    geom_mat: jax.Array
    prim_points: jax.Array
    spen_thr: jax.Array
    palm_point: jax.Array
    approach: jax.Array
    q_open: jax.Array
    q_mid: jax.Array
    q_lower: jax.Array
    q_upper: jax.Array
    type_groups: tuple = struct.field(pytree_node=False, default=())


def _keypoints_at(model: mujoco.MjModel, hand, q: np.ndarray):
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    kp = hand.keypoints
    body = np.asarray(kp.body)
    rot = data.xmat[body].reshape(-1, 3, 3)
    pos = data.xpos[body] + np.einsum("kij,kj->ki", rot, np.asarray(kp.local))
    nrm = np.einsum("kij,kj->ki", rot, np.asarray(kp.normal))
    return pos, nrm


def reference_poses(hand) -> tuple[np.ndarray, np.ndarray]:
    """(q_open, q_mid) [Q]: wrist at identity; joints at 0 clipped into range / at mid-range."""
    lo, hi = np.asarray(hand.q_lower, np.float64), np.asarray(hand.q_upper, np.float64)
    q_open = np.zeros(hand.nq)
    q_open[6:] = np.clip(0.0, lo[6:], hi[6:])
    q_mid = q_open.copy()
    q_mid[6:] = 0.5 * (lo[6:] + hi[6:])
    return q_open, q_mid


def hand_geometry(hand, cfg: SynthConfig = SynthConfig()) -> HandGeometry:
    """Derive contact candidates, palm frame, collision primitives and margins from the model."""
    model = hand.mj_model
    kp_body = np.asarray(hand.keypoints.body)
    q_open, q_mid = reference_poses(hand)
    q_ref = q_open + cfg.ref_close * (q_mid - q_open)
    pos, nrm = _keypoints_at(model, hand, q_ref)
    parent = model.body_parentid
    has_child = np.zeros(model.nbody, bool)
    has_child[parent[1:]] = True
    leaf_body = ~has_child
    leaf = leaf_body[kp_body] & (kp_body > 1)
    if not leaf.any():
        raise ValueError(f"hand {hand.name!r}: no keypoints on leaf links (fingertips); "
                         "the hand needs moving fingers for grasp synthesis")
    # Palm bodies: ancestors (inclusive) of at least two leaf bodies, i.e. where fingers branch.
    n_leaves = np.zeros(model.nbody, int)
    for b in np.nonzero(leaf_body)[0]:
        while b > 0:
            n_leaves[b] += 1
            b = parent[b]
    palm = (n_leaves[kp_body] >= 2) | (kp_body == 1)
    # Grasp centre: halfway between the fingertip centroid and the palm point nearest to it.
    tips = pos[leaf].mean(0)
    on_palm = np.nonzero(palm)[0]
    p = on_palm[np.argmin(np.linalg.norm(pos[on_palm] - tips, axis=1))]
    palm_point = pos[p]
    centre = 0.5 * (tips + palm_point)
    to_c = centre - pos
    dist = np.linalg.norm(to_c, axis=1)
    reach = dist[~palm].max()
    cos = np.einsum("kj,kj->k", nrm, to_c) / np.maximum(dist, 1e-9)
    cand = np.nonzero((cos > cfg.candidate_cos) & (dist <= reach))[0]
    if len(cand) < cfg.n_contacts:
        raise ValueError(f"hand {hand.name!r}: only {len(cand)} contact candidates; lower "
                         "SynthConfig.candidate_cos")
    # The root body sits at the origin with identity rotation (wrist q = 0), so world = root frame.
    approach = (centre - palm_point) / np.linalg.norm(centre - palm_point)

    g = np.nonzero(model.geom_group == _COLLISION_GROUP)[0]
    types = model.geom_type[g]
    bad = set(types.tolist()) - {_SPHERE, _CAPSULE, _CYLINDER, _BOX}
    if bad:
        raise ValueError(f"hand {hand.name!r}: collision geom types {sorted(bad)} unsupported; "
                         "use sphere, capsule, cylinder or box primitives")
    mats = np.stack([_quat_to_mat(qq) for qq in model.geom_quat[g]]) if len(g) else np.zeros((0, 3, 3))

    # Self-penetration margins: non-adjacent links only, never above the distance the two
    # keypoints have at the reference poses (so the open and mid poses cost nothing).
    gd = np.asarray(hand.body_graph)[kp_body][:, kp_body]
    d_ref = np.full((len(kp_body),) * 2, np.inf)
    for q in (q_open, q_mid):
        pq, _ = _keypoints_at(model, hand, q)
        d_ref = np.minimum(d_ref, np.linalg.norm(pq[:, None] - pq[None], axis=-1))
    thr = np.where(gd >= 2, np.minimum(cfg.spen_margin, d_ref), 0.0)
    # Joint bounds of the feasible set (a mimic leader's range shrunk so that its followers stay
    # in their own limits): clipping into them and setting followers keeps every joint legal.
    from mango_jax.hands.handmodel import feasible_bounds
    f_lo, f_hi = (np.asarray(b, np.float64) for b in feasible_bounds(hand))
    q_lo = np.concatenate([hand.q_lower[:6], np.maximum(hand.q_lower[6:], f_lo[6:])])
    q_hi = np.concatenate([hand.q_upper[:6], np.minimum(hand.q_upper[6:], f_hi[6:])])
    f32 = lambda a: jnp.asarray(a, jnp.float32)
    return HandGeometry(candidates=jnp.asarray(cand, jnp.int32),
                        cand_body=jnp.asarray(kp_body[cand], jnp.int32), geom_body=jnp.asarray(model.geom_bodyid[g], jnp.int32),
                        geom_type=jnp.asarray(types, jnp.int32), geom_size=f32(model.geom_size[g]),
                        geom_pos=f32(model.geom_pos[g]), geom_mat=f32(mats),
                        prim_points=f32(_primitive_points(types, model.geom_size[g], model.geom_pos[g],
                                                          mats, cfg.n_primitive_points)),
                        spen_thr=f32(thr),
                        palm_point=f32(palm_point), approach=f32(approach), q_open=f32(q_open),
                        q_mid=f32(q_mid), q_lower=f32(q_lo), q_upper=f32(q_hi),
                        type_groups=tuple((int(t), tuple(np.nonzero(types == t)[0].tolist()))
                                          for t in np.unique(types)))


def _primitive_points(types, sizes, pos, mats, n: int) -> np.ndarray:
    """n area-uniform surface points per primitive (MuJoCo size convention), in the body frame."""
    import trimesh
    out = np.zeros((len(types), n, 3))
    if n == 0:
        return out
    for i, (t, sz) in enumerate(zip(types, sizes)):
        if t == _SPHERE:
            m = trimesh.creation.icosphere(subdivisions=3, radius=sz[0])
        elif t == _CAPSULE:
            m = trimesh.creation.capsule(height=2 * sz[1], radius=sz[0])
        elif t == _CYLINDER:
            m = trimesh.creation.cylinder(radius=sz[0], height=2 * sz[1])
        else:
            m = trimesh.creation.box(extents=2 * np.asarray(sz))
        m.apply_translation(-m.bounds.mean(0))   # trimesh's capsule starts at z = 0; MuJoCo's is centred
        local, _ = trimesh.sample.sample_surface(m, n, seed=i)
        out[i] = pos[i] + local @ mats[i].T
    return out


def _quat_to_mat(q: np.ndarray) -> np.ndarray:
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, np.asarray(q, np.float64))
    return m.reshape(3, 3)


# ----------------------------------------------------------------------------- energies

def _primitive_sdf(gtype, size, p):
    """Signed distance of local points p [P,3] to one primitive of traced type gtype (MuJoCo size
    convention): all four distances are evaluated and one is selected."""
    return jnp.select([gtype == t for t in (_SPHERE, _CAPSULE, _CYLINDER)],
                      [_typed_sdf(t, size, p) for t in (_SPHERE, _CAPSULE, _CYLINDER)],
                      _typed_sdf(_BOX, size, p))


def _typed_sdf(gtype: int, size, p):
    """Signed distance of points p [..., P, 3] to primitives of static type gtype with sizes
    [..., 1, 3] (or one primitive: p [P,3], size [3]) -> [..., P]."""
    if gtype == _SPHERE:
        return _norm(p) - size[..., 0]
    if gtype == _CAPSULE:
        z = jnp.clip(p[..., 2], -size[..., 1], size[..., 1])
        return _norm(p - jnp.stack([0 * z, 0 * z, z], -1)) - size[..., 0]
    if gtype == _CYLINDER:
        rad = jnp.sqrt(p[..., 0] ** 2 + p[..., 1] ** 2 + 1e-12)
        dc = jnp.stack([rad - size[..., 0], jnp.abs(p[..., 2]) - size[..., 1]], -1)
        return _norm(jnp.maximum(dc, 0.0)) + jnp.minimum(dc.max(-1), 0.0)
    db = jnp.abs(p) - size
    return _norm(jnp.maximum(db, 0.0)) + jnp.minimum(db.max(-1), 0.0)


def force_closure(x: jax.Array, n: jax.Array) -> jax.Array:
    """E_fc = ||sum_i n_i||^2 + ||sum_i x_i x n_i||^2 for contacts x [C,3], normals n [C,3]."""
    f = n.sum(0)
    t = jnp.cross(x, n).sum(0)
    return jnp.sum(f * f) + jnp.sum(t * t)


def energy_terms(model, kp: kinematics.Keypoints, hg: HandGeometry, og: ObjectGeometry,
                 q: jax.Array, contacts: jax.Array) -> dict:
    """All energy terms of one grasp. q [Q], contacts [n_contacts] indices into hg.candidates."""
    xpos, xmat = kinematics.fk(model, q)
    pts = kinematics.world_points(xpos, xmat, kp.body, kp.local)           # [K,3]
    cx = pts[hg.candidates[contacts]]                                      # [n,3]
    cd = sdf(og, cx)
    n_in = -sdf_normal(og, cx)
    e_fc = force_closure(cx - og.centre, n_in)
    e_dis = jnp.sum(jnp.abs(cd))
    # Object points in the hand's collision primitives.
    exact = kinematics.PRECISION
    gr = jnp.einsum("gij,gjk->gik", xmat[hg.geom_body], hg.geom_mat, precision=exact)   # [Gh,3,3]
    gp = kinematics.world_points(xpos, xmat, hg.geom_body, hg.geom_pos)
    local = jnp.einsum("gji,gpj->gpi", gr, og.points[None] - gp[:, None], precision=exact)  # [Gh,P,3]
    if hg.type_groups:   # static: one distance function per type present, not all four per geom
        d_geom = jnp.concatenate([_typed_sdf(t, hg.geom_size[np.asarray(i)][:, None], local[np.asarray(i)]).ravel()
                                  for t, i in hg.type_groups])
    else:
        d_geom = jax.vmap(_primitive_sdf)(hg.geom_type, hg.geom_size, local).ravel()
    pen_obj = jnp.sum(jax.nn.relu(-d_geom))
    d_kp = sdf(og, pts)
    pen_kp = jnp.sum(jax.nn.relu(-d_kp))
    if hg.prim_points.shape[1]:   # static: primitive surface points inside the object
        pw = xpos[hg.geom_body][:, None] + jnp.einsum("gij,gsj->gsi", xmat[hg.geom_body], hg.prim_points,
                                                       precision=exact)
        d_prim = sdf(og, pw)
        pen_kp = pen_kp + jnp.sum(jax.nn.relu(-d_prim))
        d_kp = jnp.concatenate([d_kp, d_prim.ravel()])
    diff = pts[:, None] - pts[None]
    dpp = jnp.sqrt(jnp.sum(diff * diff, -1) + 1e-12)
    e_spen = 0.5 * jnp.sum(jax.nn.relu(hg.spen_thr - dpp))
    j = q[6:]
    e_joints = jnp.sum(jax.nn.relu(j - hg.q_upper[6:]) + jax.nn.relu(hg.q_lower[6:] - j))
    depth = jnp.maximum(jnp.max(jax.nn.relu(-d_geom)), jnp.max(jax.nn.relu(-d_kp)))
    return dict(fc=e_fc, dis=e_dis, pen=pen_obj + pen_kp, spen=e_spen, joints=e_joints,
                max_depth=depth, max_contact_dist=jnp.max(jnp.abs(cd)))


def total_energy(terms: dict, cfg: SynthConfig) -> jax.Array:
    return (terms["fc"] + cfg.w_dis * terms["dis"] + cfg.w_pen * terms["pen"]
            + cfg.w_spen * terms["spen"] + cfg.w_joints * terms["joints"])


# ----------------------------------------------------------------------------- initialisation

def init_grasp(key: jax.Array, hg: HandGeometry, og: ObjectGeometry, cfg: SynthConfig,
               mimic=()) -> jax.Array:
    """A random initial q [Q]: palm facing the object from a random direction, just outside it."""
    kd, kroll, ktilt, kdist, kclose, knoise = jax.random.split(key, 6)
    d = jax.random.normal(kd, (3,))
    d = d / jnp.linalg.norm(d)                       # approach from the object centre outwards
    r = rotation_between(hg.approach, -d)          # palm approach axis points at the object
    r = axis_angle(-d * jax.random.uniform(kroll, (), maxval=2 * jnp.pi)) @ r
    r = axis_angle(cfg.init_tilt * jax.random.normal(ktilt, (3,))) @ r
    support = jnp.max((og.points - og.centre) @ d)
    dist = jax.random.uniform(kdist, (), minval=cfg.init_dist[0], maxval=cfg.init_dist[1])
    t = og.centre + d * (support + dist) - r @ hg.palm_point
    u = jax.random.uniform(kclose, (), minval=cfg.init_close[0], maxval=cfg.init_close[1])
    rng = hg.q_upper[6:] - hg.q_lower[6:]
    j = hg.q_open[6:] + u * (hg.q_mid[6:] - hg.q_open[6:])
    j = j + cfg.init_joint_noise * rng * jax.random.normal(knoise, j.shape)
    j = jnp.clip(j, hg.q_lower[6:], hg.q_upper[6:])
    q = jnp.concatenate([t, euler_xyz(r), j])
    return _mimic(q, mimic)


def _mimic(q, mimic):
    for idx, leader, mult, off in mimic:
        q = q.at[..., idx].set(mult * q[..., leader] + off)
    return q


# ----------------------------------------------------------------------------- optimiser

@struct.dataclass
class SynthResult:
    """q [B,Q] final grasps (joints clipped into limits); contacts [B,n_contacts] keypoint
    indices; energy [B]; terms: dict of [B] energy terms at q (fc, dis, pen, spen, joints,
    max_depth, max_contact_dist); accept_rate [B]."""
    q: jax.Array
    contacts: jax.Array
    energy: jax.Array
    terms: dict
    accept_rate: jax.Array


def on_distinct_links(hg: HandGeometry, c: jax.Array) -> jax.Array:
    """True when the contacts c [n] (indices into hg.candidates) lie on n different links."""
    b = hg.cand_body[c]
    return ~jnp.any((b[:, None] == b[None]) & jnp.tri(len(b), k=-1, dtype=bool))


def sample_contacts(key: jax.Array, hg: HandGeometry, n: int, distinct: bool,
                    tries: int = 64) -> jax.Array:
    """n contact indices [n] into hg.candidates, uniform; with ``distinct`` the first of
    ``tries`` draws whose contacts lie on different links (the last draw if none does)."""
    if not distinct:
        return jax.random.randint(key, (n,), 0, hg.candidates.shape[0])
    c = jax.random.randint(key, (tries, n), 0, hg.candidates.shape[0])
    ok = jax.vmap(lambda ci: on_distinct_links(hg, ci))(c)
    return c[jnp.argmax(ok.at[-1].set(True))]


def make_synth_fn(hand, cfg: SynthConfig = SynthConfig(), over_objects: bool = False):
    """Build ``synth(model, hg, og, keys [B]) -> SynthResult`` (jitted) for one hand.

    ``model`` is ``hand.mjx_model`` and ``hg = hand_geometry(hand, cfg)``; ``og`` is one
    ObjectGeometry (every grasp on the same object) and each grasp gets its own key. The hand's
    topology and cfg are static; one compile per (hand, batch size) serves every object.
    With ``over_objects=True``, ``og`` is a stack of O objects (:func:`stack_objects`), keys are
    [O, B] and every result field gains a leading O axis: one call fills a large accelerator.
    """
    mimic = tuple(hand.mimic)
    kp = kinematics.Keypoints(local=jnp.asarray(hand.keypoints.local, jnp.float32),
                              normal=jnp.asarray(hand.keypoints.normal, jnp.float32),
                              body=jnp.asarray(hand.keypoints.body, jnp.int32))

    def energy(model, hg, og, q, c):
        terms = energy_terms(model, kp, hg, og, _mimic(q, mimic), c)
        return total_energy(terms, cfg), terms

    def project(q, hg):
        # Joint limits by projection after every step; E_joints is then 0 and only reported.
        return _mimic(q.at[6:].set(jnp.clip(q[6:], hg.q_lower[6:], hg.q_upper[6:])), mimic)

    def one(model, hg, og, key):
        k_init, k_c, k_loop = jax.random.split(key, 3)
        q = project(init_grasp(k_init, hg, og, cfg, mimic), hg)
        n_cand = hg.candidates.shape[0]
        c = sample_contacts(k_c, hg, cfg.n_contacts, cfg.distinct_links)
        vg = jax.value_and_grad(lambda q, c: energy(model, hg, og, q, c), has_aux=True)
        terms0 = jax.eval_shape(lambda: energy(model, hg, og, q, c)[1])
        terms0 = jax.tree_util.tree_map(lambda s: jnp.zeros(s.shape, s.dtype), terms0)

        def step(carry, t):
            # Step 0 only evaluates the initial state (e = inf, g = 0: one compiled energy).
            q, c, e, g, terms, ema, key, acc = carry
            key, k_sw, k_new, k_acc = jax.random.split(key, 4)
            temp = cfg.temp_start * cfg.temp_decay ** (t // cfg.decay_every)
            s = cfg.step_size * temp / cfg.temp_start
            ema = cfg.ema_decay * ema + (1 - cfg.ema_decay) * g * g
            q2 = project(q - s * g / (jnp.sqrt(ema) + 1e-6), hg)
            sw = (jax.random.uniform(k_sw, (cfg.n_contacts,)) < cfg.switch_prob) & (t > 0)
            c2 = jnp.where(sw, jax.random.randint(k_new, (cfg.n_contacts,), 0, n_cand), c)
            if cfg.distinct_links:   # a switch that would share a link is not proposed
                c2 = jnp.where(on_distinct_links(hg, c2), c2, c)
            (e2, terms2), g2 = vg(q2, c2)
            ok = (jax.random.uniform(k_acc) < jnp.exp((e - e2) / temp)) & jnp.isfinite(e2)
            ok = ok & jnp.all(jnp.isfinite(g2))
            pick = lambda a, b: jax.tree_util.tree_map(lambda x, y: jnp.where(ok, x, y), a, b)
            return (pick(q2, q), pick(c2, c), pick(e2, e), pick(g2, g), pick(terms2, terms), ema,
                    key, acc + ok.astype(jnp.float32)), None

        carry = (q, c, jnp.asarray(jnp.inf), jnp.zeros_like(q), terms0, jnp.zeros_like(q),
                 k_loop, jnp.zeros(()))
        (q, c, e, _, terms, _, _, acc), _ = jax.lax.scan(step, carry, jnp.arange(cfg.n_iter + 1))
        return SynthResult(q=q, contacts=hg.candidates[c], energy=e, terms=terms,
                           accept_rate=(acc - 1) / cfg.n_iter)

    fn = jax.vmap(one, in_axes=(None, None, None, 0))
    if over_objects:
        fn = jax.vmap(fn, in_axes=(None, None, 0, 0))
    return jax.jit(fn)


def synthesize(hand, og: ObjectGeometry, key: jax.Array, n: int,
               cfg: SynthConfig = SynthConfig(), synth_fn=None, hg: HandGeometry | None = None
               ) -> SynthResult:
    """Synthesise n grasps of ``hand`` on one object. Convenience wrapper (host side)."""
    synth_fn = synth_fn or make_synth_fn(hand, cfg)
    hg = hg if hg is not None else hand_geometry(hand, cfg)
    return synth_fn(hand.mjx_model, hg, og, jax.random.split(key, n))
