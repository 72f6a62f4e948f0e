"""Simulation test (mango_jax.sim) on the real hands and objects.

The holding grasp is a fixture found with the C path (barrett closed onto contactdb+cube_medium
from a pre-grasp, experiments/sim_grasps.py); everything else is derived from it here.
"""
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from mango_jax import hands, sim

FIXTURE = Path(__file__).parent / "fixtures" / "sim_hold_barrett_cube_medium.npz"
HAND, OBJ = "barrett", "contactdb+cube_medium"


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
    again = sim.evaluate(scene, None, batch, key=None, backend="c", nthread=1)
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
    import sys
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "experiments"))
    import sim_grasps
    h = hands.load_hand(hand)
    from mango_jax import objects
    obj = objects.load_object(OBJ)
    q = sim_grasps.pregrasps(h, obj, 3, np.random.default_rng(0))
    deep = q[:1].copy()
    deep[:, :3] *= 0.3          # pulled towards the object: deep initial penetration
    r = sim.evaluate(hand, obj, np.concatenate([q, deep]), backend="c", nthread=2)
    assert not r.diverged.any()
    assert r.penetration[-1] > 0


def test_mjx_agrees_with_c(scene, batch, res_c):
    r = sim.evaluate(scene, None, batch, backend="mjx")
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


def test_ramped_closing_mjx_matches_c(q_hold):
    ramped = sim.make_scene(HAND, OBJ, dataclasses.replace(sim.SimConfig(), ramp_time=0.6, chunk=1))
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
