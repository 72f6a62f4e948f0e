"""Simulation test (mango_jax.sim) on the real hands and objects.

The holding grasp is a fixture found with the C path (barrett closed onto contactdb+cube_medium
from a pre-grasp, experiments/sim_grasps.py); everything else is derived from it here.
"""
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from mango_jax import hands, sim

FIXTURE = Path(__file__).parent / "fixtures" / "sim_hold_barrett_cube_medium.npz"
HAND, OBJ = "barrett", "contactdb+cube_medium"
# Labels of fixed batches from the MJX path as it was before one compilation per hand (code at
# commit 944a6f0, per hand x object compilation): experiments/sim_compile_count.py record.
BEFORE = Path(__file__).resolve().parent.parent / "experiments" / "results" / "sim_compile_before.json"
OBJ_8HULLS = "ycb+mustard_bottle"


@pytest.fixture(scope="module")
def scene():
    return sim.make_scene(HAND, OBJ)


@pytest.fixture(scope="module")
def q_hold():
    with np.load(FIXTURE) as z:
        return z["q"].astype(np.float32)


def _far(q):
    q = q.copy()
    q[:, :3] += np.array([0.5, 0.0, 0.0], np.float32)
    return q


def _buried(q):
    """Palm centre moved onto the object centre (wrist shifted so the base link sits inside)."""
    h = hands.load_hand(HAND)
    m = h.mj_model
    import mujoco
    d = mujoco.MjData(m)
    d.qpos[:] = q[0]
    mujoco.mj_kinematics(m, d)
    palm = d.xipos[1]
    out = q.copy()
    out[:, :3] -= palm.astype(np.float32)
    return out


@pytest.fixture(scope="module")
def batch(q_hold):
    return np.concatenate([q_hold, _far(q_hold), _buried(q_hold)])


@pytest.fixture(scope="module")
def res_c(scene, batch):
    return sim.evaluate(scene, None, batch, backend="c", nthread=2)


def test_hold_succeeds(res_c):
    assert res_c.success[0]
    assert not res_c.diverged[0]
    assert res_c.displacement[0] < 0.02
    assert res_c.contact_count[0] > 0


def test_far_hand_fails(res_c):
    assert not res_c.success[1]
    assert res_c.contact_count[1] == 0
    assert res_c.penetration[1] == 0.0
    # Pushed freely for 6 s at 0.5 g the object travels metres.
    assert res_c.displacement[1] > 1.0


def test_buried_palm_flagged_by_penetration(res_c):
    assert res_c.penetration[2] > 0.02
    assert res_c.penetration[2] > 3 * res_c.penetration[0]


def test_same_inputs_same_labels(scene, batch, res_c):
    again = sim.evaluate(scene, None, batch, backend="c", nthread=1)
    np.testing.assert_array_equal(again.success, res_c.success)
    np.testing.assert_allclose(again.displacement, res_c.displacement, rtol=0, atol=1e-6)


def test_closing_directions(scene, q_hold):
    d = sim.closing_directions(scene, None, q_hold)
    assert d.shape == (1, scene.hand.n_joints)
    assert set(np.unique(d)) <= {-1.0, 1.0}
    # Barrett's finger flexion joints (ranges [-2.44, 0] and [-0.785, 0]) close towards negative
    # angles; the fixture wraps the cube, so geometry must say -1 for every one of them.
    names = scene.hand.joint_names[6:]
    flex = [i for i, n in enumerate(names) if "med" in n or "dist" in n]
    assert len(flex) == 6
    np.testing.assert_array_equal(d[0, flex], -1.0)
    qpos0, ctrl = sim.initial_state(scene, q_hold, d)
    h = scene.hand
    assert np.all(qpos0[:, 6:h.nq] >= h.q_lower[6:] - 1e-6)
    assert np.all(qpos0[:, 6:h.nq] <= h.q_upper[6:] + 1e-6)
    # Outer is on the opening side of q, inner on the closing side (or clipped at a limit).
    assert np.all(d * (qpos0[:, 6:h.nq] - q_hold[:, 6:]) <= 1e-6)
    target = np.zeros_like(qpos0[:, :h.nq])
    target[:, scene.act_qadr] = ctrl
    assert np.all(d * (target[:, 6:] - q_hold[:, 6:]) >= -1e-6)


def test_directions_override(scene, q_hold):
    d = sim.closing_directions(scene, None, q_hold)
    a = sim.evaluate(scene, None, q_hold, backend="c", nthread=1)
    b = sim.evaluate(scene, None, q_hold, backend="c", nthread=1, directions=d)
    np.testing.assert_array_equal(a.displacement, b.displacement)
    c = sim.evaluate(scene, None, q_hold, backend="c", nthread=1, directions=-d)
    assert not np.array_equal(a.displacement, c.displacement)
    with pytest.raises(ValueError, match="directions"):
        sim.evaluate(scene, None, q_hold, backend="c", directions=d[:, :-1])


def test_rollout_trajectory_for_rendering(scene, q_hold):
    traj = sim.rollout_trajectory(scene, q_hold[0])
    assert traj.shape == (scene.cfg.total_steps, scene.nq) and np.isfinite(traj).all()
    # the wrist is held by its servos at the grasp pose
    np.testing.assert_allclose(traj[-1, :3], q_hold[0, :3], atol=5e-3)


def test_bad_inputs(scene, q_hold):
    with pytest.raises(ValueError, match="shape"):
        sim.evaluate(scene, None, q_hold[:, :-1], backend="c")
    with pytest.raises(ValueError, match=r"\[B,"):
        sim.evaluate(scene, None, q_hold[0], backend="c")
    bad = q_hold.copy()
    bad[0, 8] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        sim.evaluate(scene, None, bad, backend="c")
    bad = q_hold.copy()
    bad[0, 7] = 10.0
    with pytest.raises(ValueError, match="outside its limits"):
        sim.evaluate(scene, None, bad, backend="c")
    with pytest.raises(ValueError, match="backend"):
        sim.evaluate(scene, None, q_hold, backend="gpu")
    with pytest.raises(ValueError, match="timestep"):
        sim.make_scene(HAND, OBJ, dataclasses.replace(sim.SimConfig(), timestep=0.01))


def test_divergence_is_failure(q_hold):
    """Trap (a): stiff servos on light links diverge; it must read as failure, not a hold."""
    cfg = dataclasses.replace(sim.SimConfig(), joint_kp=1e7, joint_armature=1e-7,
                              joint_force_limit=1e9, damping_ratio=0.0, integrator="euler")
    r = sim.evaluate(HAND, OBJ, q_hold, cfg=cfg, backend="c", nthread=1)
    assert r.diverged[0]
    assert not r.success[0]


@pytest.mark.parametrize("hand", ["shadowhand", "allegro", "barrett", "sharpawave"])
def test_each_hand_stable_through_protocol(hand):
    """Every hand alone, through the whole protocol, near and deep in the object: no divergence."""
    from mango_jax.sim import grasps as sim_grasps
    h = hands.load_hand(hand)
    from mango_jax import objects
    obj = objects.load_object(OBJ)
    q = sim_grasps.pregrasps(h, obj, 3, np.random.default_rng(0))
    deep = q[:1].copy()
    deep[:, :3] *= 0.3          # pulled towards the object: deep initial penetration
    r = sim.evaluate(hand, obj, np.concatenate([q, deep]), backend="c", nthread=2)
    assert not r.diverged.any()
    assert r.penetration[-1] > 0


@pytest.fixture(scope="module")
def before():
    rec = json.loads(BEFORE.read_text())
    return {(c["hand"], c["object"]): c for c in rec["cases"]}


@pytest.fixture(scope="module")
def res_mjx(scene, batch):
    """MJX on the module's batch, and how many compilations it added (0 or 1)."""
    n0 = sim.mjx_compile_count()
    r = sim.evaluate(scene, None, batch, backend="mjx")
    return r, sim.mjx_compile_count() - n0


def _assert_as_before(r, ref):
    """Same labels as the recorded per-object compilation. The penetration (one collision pass
    at q) agrees to float rounding; the rollout's displacement and final contact count do not
    bit for bit: 1400 steps of contact dynamics amplify rounding-level changes (padded hulls,
    more constraint rows, the model as an argument instead of constants) to millimetres, as
    much as moving the wrist by 1e-7 m or changing the batch size does on either code
    (experiments/results/sim_compile.md, "Labels")."""
    np.testing.assert_array_equal(r.success, ref["success"])
    np.testing.assert_array_equal(r.diverged, ref["diverged"])
    np.testing.assert_allclose(r.penetration, ref["penetration"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(r.displacement, ref["displacement"], rtol=0.01, atol=0.01)


def test_mjx_agrees_with_c(res_mjx, res_c):
    r = res_mjx[0]
    np.testing.assert_array_equal(r.success, res_c.success)
    assert not r.diverged.any()
    np.testing.assert_allclose(r.penetration, res_c.penetration, atol=2e-3)
    # Held grasp: small displacement on both; far hand: the object is lost (metres) on both
    # (the pushed object may hit the hand on its way, so the distances themselves differ).
    assert r.displacement[0] < 0.02
    assert r.displacement[1] > 1.0 and r.contact_count[1] == 0


def test_ramped_closing_moves_the_targets_gradually(q_hold):
    cfg = sim.SimConfig(ramp_time=0.6)
    ramped = sim.make_scene(HAND, OBJ, cfg)
    step = sim.make_scene(HAND, OBJ)
    d = sim.closing_directions(step, None, q_hold)
    qpos0, _ = sim.initial_state(step, q_hold, d)
    a, b = sim.rollout_trajectory(step, q_hold[0]), sim.rollout_trajectory(ramped, q_hold[0])
    j = slice(6, step.hand.nq)
    k = int(0.05 / cfg.timestep)      # after 50 ms the step servos are far along, the ramp is not
    assert np.abs(b[k, j] - qpos0[0, j]).sum() < 0.5 * np.abs(a[k, j] - qpos0[0, j]).sum()
    assert sim.evaluate(ramped, None, q_hold, backend="c", nthread=1).success[0]   # still holds
    with pytest.raises(ValueError, match="ramp_time"):
        sim.make_scene(HAND, OBJ, sim.SimConfig(ramp_time=2.0))


def test_mjx_labels_as_before_on_the_same_inputs(res_mjx, batch, before):
    """The padded object shape changes no label (1-hull cube in 8 slots) against the old
    per-object compilation, on the same grasps; the C path is untouched."""
    ref = before[(HAND, OBJ)]
    np.testing.assert_array_equal(batch, np.asarray(ref["q"], np.float32))
    _assert_as_before(res_mjx[0], ref["mjx"])


def test_c_labels_as_before(res_c, before):
    ref = before[(HAND, OBJ)]["c"]
    np.testing.assert_array_equal(res_c.success, ref["success"])
    np.testing.assert_allclose(res_c.displacement, ref["displacement"], rtol=0, atol=1e-6)


def test_mjx_one_compilation_serves_two_objects(res_mjx, before):
    """A second object (8 hulls against the cube's 1) runs on the first one's compilation,
    with the labels the old per-object compilation gave it."""
    assert res_mjx[1] <= 1
    ref = before[(HAND, OBJ_8HULLS)]
    other = sim.make_scene(HAND, OBJ_8HULLS)
    assert other.n_hulls == 8 and ref["n_hulls"] == 8
    n0 = sim.mjx_compile_count()
    assert n0 >= 1
    r = sim.evaluate(other, None, np.asarray(ref["q"], np.float32), backend="mjx")
    assert sim.mjx_compile_count() == n0
    _assert_as_before(r, ref["mjx"])


def test_mjx_batch_of_two_objects_gives_each_its_labels(res_mjx, batch, before):
    """evaluate_many mixes two objects' grasps in one MJX batch (each grasp gathers its object's
    model): every scene gets the labels its own run gave, the penetration to float rounding,
    from one compilation for any number of objects (the stack has a fixed number of slots)."""
    ref = before[(HAND, OBJ_8HULLS)]
    scenes = [sim.make_scene(HAND, OBJ), sim.make_scene(HAND, OBJ_8HULLS)]
    q8 = np.asarray(ref["q"], np.float32)
    n0 = sim.mjx_compile_count()
    r_cube, r_8 = sim.evaluate_many(scenes, [batch, q8], backend="mjx")
    assert sim.mjx_compile_count() - n0 == 1
    _assert_as_before(r_cube, before[(HAND, OBJ)]["mjx"])
    _assert_as_before(r_8, ref["mjx"])
    np.testing.assert_allclose(r_cube.penetration, res_mjx[0].penetration, rtol=0, atol=1e-6)
    # three scenes, another split of the batch, and phases of another length (the step count is
    # data): no new compilation
    n1 = sim.mjx_compile_count()
    short = sim.SimConfig(close_time=0.02, push_time=0.02)
    brief = [sim.make_scene(HAND, OBJ, short), sim.make_scene(HAND, OBJ_8HULLS, short)]
    r = sim.evaluate_many(brief[::-1] + brief[:1], [q8[:2], batch[:2], np.concatenate([batch[2:], q8[2:]])],
                          backend="mjx")
    assert sim.mjx_compile_count() == n1
    # 4 steps per phase (0.14 s in all) where the protocol has 7 s: the object the far hand
    # (row 1 of the cube's batch) never holds has moved centimetres, not metres
    assert r[1].displacement[1] < 0.5 and r_cube.displacement[1] > 1.0
    with pytest.raises(ValueError, match="one hand"):
        sim.evaluate_many([scenes[0], sim.make_scene("allegro", OBJ)], [batch, batch], backend="mjx")
    with pytest.raises(ValueError, match="2 scenes need as many"):
        sim.evaluate_many(scenes, [batch], backend="mjx")


def _hull_convex(obj, k=None):
    """MJX convex data of hull k of an object (None: its hull with the fewest vertices)."""
    import mujoco
    from mujoco.mjx._src import mesh
    from mango_jax import objects
    hulls = objects.convex_decomposition(objects.load_object(obj))
    h = hulls[k] if k is not None else min(hulls, key=lambda h: len(h.vertices))
    spec = mujoco.MjSpec()
    spec.add_mesh(name="h", uservert=np.asarray(h.vertices, np.float32).ravel(),
                  userface=np.asarray(h.faces, np.int32).ravel())
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname="h")
    return mesh.convex(spec.compile(), 0)


def test_padded_hull_collides_exactly_as_the_original():
    """pad_convex only repeats entries, which MJX's colliders (max/argmax, first-index ties) never
    see: sphere and capsule against a hull give bit-identical contacts padded or not, a box the
    same contacts to float32 rounding."""
    import jax
    import jax.numpy as jnp
    from mujoco.mjx._src import collision_convex as cc
    from mujoco.mjx._src import mesh
    from mujoco.mjx._src.collision_types import ConvexInfo, GeomInfo
    from mango_jax.sim import mjx_batch

    orig = _hull_convex(OBJ_8HULLS)     # 26 vertices, 36 faces (triangles and quads), 58 edges
    assert len(orig.vert) >= 8 and len(orig.face) < 60 and len(orig.edge) < 90
    assert orig.face.shape[1] < 20
    padded = mjx_batch.pad_convex(orig, mjx_batch.DEFAULT_PAD)
    assert padded.vert.shape == (32, 3) and padded.face.shape == (60, 20, 3)
    rng = np.random.default_rng(0)
    n = 64
    centre = np.asarray(orig.vert).mean(0)
    rad = np.abs(np.asarray(orig.vert) - centre).max()
    pos = jnp.asarray(centre + rng.uniform(-1.2, 1.2, (n, 3)) * rad, jnp.float32)
    quat = rng.normal(size=(n, 4))
    mat = jnp.asarray(np.stack([_quat_mat(x / np.linalg.norm(x)) for x in quat]), jnp.float32)
    size = jnp.asarray(np.c_[rng.uniform(0.2, 0.6, (n, 2)) * rad, rng.uniform(0.2, 0.6, n) * rad],
                       jnp.float32)
    eye, zero = jnp.eye(3), jnp.zeros(3)

    def hull(c):
        return ConvexInfo(zero, eye, jnp.ones(3), c.vert, c.face, c.face_normal, c.edge,
                          c.edge_face_normal)

    @jax.jit
    def contacts(c):
        h = hull(c)
        g = GeomInfo(pos, mat, size)
        sph = jax.vmap(lambda gi: cc._sphere_convex(gi, h))(g)
        cap = jax.vmap(lambda gi: cc._capsule_convex(gi, h))(g)
        box = mesh.box(g)
        box_axes = jax.tree_util.tree_map(lambda x: None, box).replace(pos=0, mat=0, size=0, face=0, vert=0)
        bx = jax.vmap(lambda b: cc._convex_convex(b, h), in_axes=(box_axes,))(box)
        return sph, cap, bx

    a, b = contacts(orig), contacts(padded)
    for x, y in zip(jax.tree_util.tree_leaves(a[:2]), jax.tree_util.tree_leaves(b[:2])):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))      # sphere, capsule: bits
    # box: the same faces clipped (equal normals); the same contacts to float32 rounding (~1e-9 m:
    # XLA's arithmetic on polygons of 20 vs 4 vertices). A clipped polygon of 3 points fills the
    # 4th slot with a copy of one of them, and which copy is a rounding-level tie, so each box's
    # contacts compare as a set of (depth, point) rows.
    np.testing.assert_array_equal(np.asarray(a[2][2]), np.asarray(b[2][2]))
    ca = np.concatenate([np.asarray(a[2][0])[..., None], np.asarray(a[2][1])], -1)   # [n, 4, 4]
    cb = np.concatenate([np.asarray(b[2][0])[..., None], np.asarray(b[2][1])], -1)
    gap = np.abs(ca[:, :, None] - cb[:, None]).max(-1)                              # [n, 4, 4]
    assert gap.min(2).max() < 1e-7 and gap.min(1).max() < 1e-7, (gap.min(2).max(), gap.min(1).max())
    assert (np.abs(ca - cb).max((1, 2)) < 1e-7).mean() > 0.9      # mostly even in slot order
    # the poses do touch the hull: sphere, capsule and box each penetrate in some
    for dist in (a[0][0], a[1][0], a[2][0]):
        assert (np.asarray(dist) < 0).any()


def _quat_mat(q):
    import mujoco
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, q)
    return m.reshape(3, 3)


def test_padded_shape_bounds_and_errors():
    from mango_jax.sim import mjx_batch
    pad = mjx_batch.DEFAULT_PAD
    assert (pad.n_hulls, pad.n_vert, pad.n_face, pad.face_vert, pad.n_edge) == (8, 32, 60, 20, 90)
    with pytest.raises(ValueError, match="slots"):
        mjx_batch.HullPad(n_hulls=0).check(1, OBJ)
    with pytest.raises(ValueError, match="exceeds"):
        mjx_batch.pad_convex(_hull_convex(OBJ), mjx_batch.HullPad(n_vert=4))


def test_ramped_closing_mjx_matches_c(q_hold):
    # A 1-slot padded shape (the cube has 1 hull) keeps this compilation as cheap as the cube's
    # own; the default 8-slot shape is exercised above.
    from mango_jax.sim import mjx_batch
    ramped = sim.make_scene(HAND, OBJ, dataclasses.replace(sim.SimConfig(), ramp_time=0.6, chunk=1),
                            pad=mjx_batch.HullPad(n_hulls=1))
    c = sim.evaluate(ramped, None, q_hold, backend="c", nthread=1)
    m = sim.evaluate(ramped, None, q_hold, backend="mjx")
    np.testing.assert_array_equal(m.success, c.success)
    assert m.displacement[0] < 0.02 and not m.diverged.any()


def _closing_times(cfg: sim.SimConfig, hand="shadowhand", frac=0.6):
    """Time (s) each hand joint takes to cover frac of its closing path, hand far from the object."""
    sc = sim.make_scene(hand, OBJ, cfg)
    h = sc.hand
    q = np.zeros((1, h.nq), np.float32)
    q[0, 6:] = 0.5 * (h.q_lower[6:] + h.q_upper[6:])
    q[0, 0] = 0.5                                   # 0.5 m away: no contact
    d = sim.closing_directions(sc, None, q)
    qpos0, _ = sim.initial_state(sc, q, d)
    tr = sim.rollout_trajectory(sc, q[0])
    j = np.arange(6, h.nq)
    path = tr[:sc.cfg.close_steps, j] - qpos0[0, j]
    total = (q[0, j] - qpos0[0, j]) / (1 - sc.cfg.inner_frac / (sc.cfg.outer_frac + sc.cfg.inner_frac))
    moving = np.abs(total) > 1e-3
    done = np.abs(path[:, moving]) >= frac * np.abs(total[moving])
    return (np.argmax(done, 0) + 1) * sc.cfg.timestep


def test_every_joint_closes_at_one_bandwidth():
    """Inertia-scaled gains: a joint carrying the whole hand closes as fast as a fingertip joint;
    with one kp for all it lags (the shadowhand closing failure, results/sim.md)."""
    t = _closing_times(sim.SimConfig())
    assert t.max() < 1.2 * t.min(), t
    t_none = _closing_times(dataclasses.replace(sim.SimConfig(), gain_scaling="none"))
    assert t_none.max() > 1.5 * t_none.min(), t_none
    with pytest.raises(ValueError, match="gain_scaling"):
        sim.make_scene(HAND, OBJ, dataclasses.replace(sim.SimConfig(), gain_scaling="per-hand"))


def test_manifold_probe_keeps_each_pairs_deepest_points():
    """experiments/sim_manifold_probe.py's cap on MJX's Contact: per geom pair the k deepest points
    keep their distance (ties to the lower index), the rest move to 1 m; checked against a loop."""
    import sys
    import jax.numpy as jnp
    from mujoco.mjx._src.types import Contact
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "experiments"))
    from sim_manifold_probe import cap_pairs

    rng = np.random.default_rng(0)
    geom = np.array([[1, 5]] * 4 + [[2, 5]] * 3 + [[1, 6]] + [[5, 1]] * 2, np.int32)   # (5, 1) != (1, 5)
    perm = rng.permutation(len(geom))
    geom = geom[perm]
    dist = rng.uniform(-0.01, 0.01, len(geom)).astype(np.float32)
    dist[np.flatnonzero((geom == [1, 5]).all(1))[:2]] = -0.004         # a tie inside one pair
    n = len(geom)
    z = jnp.zeros((n, 3))
    c = Contact(dist=jnp.asarray(dist), pos=z, frame=jnp.zeros((n, 3, 3)), includemargin=jnp.zeros(n),
                friction=jnp.zeros((n, 5)), solref=jnp.zeros((n, 2)), solreffriction=jnp.zeros((n, 2)),
                solimp=jnp.zeros((n, 5)), dim=np.full(n, 3), geom1=geom[:, 0], geom2=geom[:, 1],
                geom=jnp.asarray(geom), efc_address=np.zeros(n, np.int32))
    for k in (1, 2, 3):
        got = np.asarray(cap_pairs(c, k).dist)
        want = np.ones(n, np.float32)
        for pair in {tuple(g) for g in geom}:
            idx = np.flatnonzero((geom == pair).all(1))
            keep = idx[np.lexsort((idx, dist[idx]))][:k]                 # deepest first, then index
            want[keep] = dist[keep]
        np.testing.assert_array_equal(got, want)
        assert (got < 1).sum() == sum(min(k, m) for m in (4, 3, 1, 2))
