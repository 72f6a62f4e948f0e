"""The interaction-field model: pre-grasp initialisation, training data, loss, step, resume,
data parallelism and the release, on the committed hands, grasps, Gaussians and encoder."""
from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mango_jax import assets, config, fields
from mango_jax.hands import handmodel, kinematics
from mango_jax.dataset import field_data as fd
from mango_jax.nets import FieldNetConfig
from mango_jax.train import field as T

OBJECTS = ("contactdb+alarm_clock", "contactdb+hammer")
TINY = T.FieldTrainConfig(
    net=FieldNetConfig(d=16, heads=2, knn=4, local_blocks=1, global_blocks=1, cross_blocks=1, dz=8,
                       pair_hidden=(16, 8)),
    batch_size=2, lr=1e-3, warmup_steps=0, epochs=0.02, train_hands=("barrett",),
    train_objects=OBJECTS, log_every=2, eval_every=1000, val_max=2, ckpt_every=3,
    # fixed data: the step counts of these tests are epochs over barrett's 284 nominal training
    # grasps of OBJECTS (the robust default keeps 122)
    data=fd.FieldDataConfig(grasps="nominal"))


@pytest.fixture(scope="module")
def data():
    return T.load_data(TINY)


@pytest.mark.parametrize("name", ["shadowhand", "barrett", "sharpawave"])
def test_initial_q_faces_a_primitive_from_outside(name):
    hm = handmodel.hand_model(name)
    prims = fd.load_primitives([OBJECTS[0]])
    ps = jax.tree_util.tree_map(lambda a: a[0], prims)
    keys = jax.random.split(jax.random.key(3), 16)
    q0 = jax.jit(jax.vmap(lambda k: handmodel.initial_q(k, hm, ps)))(keys)
    assert q0.shape == (16, hm.nq)
    # Fingers open: joints at the canonical open pose, mimic couplings kept.
    np.testing.assert_allclose(q0[:, 6:], np.broadcast_to(hm.q_open[6:], q0[:, 6:].shape), atol=1e-6)
    np.testing.assert_allclose(kinematics.apply_mimic(hm, q0), q0, atol=1e-6)
    # The palm point sits 3-6 cm out along the drawn primitive's normal, the approach axis
    # pointing back at it: recover the primitive from the palm point and check both.
    xpos, xmat = jax.vmap(lambda q: kinematics.fk(hm.model, q))(q0)
    root = 1
    palm = xpos[:, root] + jnp.einsum("bij,j->bi", xmat[:, root], hm.palm_point)
    appr = jnp.einsum("bij,j->bi", xmat[:, root], hm.approach)
    d = palm[:, None] - ps.mu[None]                                   # [B, G, 3]
    along = jnp.einsum("bgi,gi->bg", d, ps.normal)
    off_axis = jnp.linalg.norm(d - along[..., None] * ps.normal[None], axis=-1)
    j = jnp.argmin(off_axis + 10 * (along < 0), axis=1)
    b = jnp.arange(16)
    assert np.all(off_axis[b, j] < 1e-4)
    assert np.all((along[b, j] > 0.03 - 1e-4) & (along[b, j] < 0.06 + 1e-4))
    np.testing.assert_allclose(jnp.einsum("bi,bi->b", appr, ps.normal[j]), -1.0, atol=1e-4)


def test_nearest_pairing_starts_q0_facing_the_grasp(data):
    """data.q0='nearest': a sample's q0 starts facing its grasp (closer than a uniform draw), the
    approach axis still against the chosen primitive's normal."""
    g, hm = data.grasps[0], data.hands[0]
    rows = jnp.asarray(g.train[::30][:8])
    near = T.batch_for(data, 0, rows, jax.random.key(5), TINY)
    far = T.batch_for(data, 0, rows, jax.random.key(5), dataclasses.replace(
        TINY, data=dataclasses.replace(TINY.data, q0="uniform")))
    err = lambda b: float(jnp.linalg.norm(b.p0 - b.p_star, axis=-1).mean())
    assert err(near) < 0.7 * err(far)
    with pytest.raises(ValueError, match="data.q0="):
        T.validate(dataclasses.replace(TINY, data=dataclasses.replace(TINY.data, q0="closest")))


def test_training_data_never_reads_test_objects():
    hm = handmodel.hand_model("barrett")
    test_obj = assets.split_objects("cmap.test")[0]
    with pytest.raises(ValueError, match="not in cmap.train"):
        fd.load_hand_grasps(hm, [OBJECTS[0], test_obj], fd.FieldDataConfig())
    with pytest.raises(ValueError, match="not in cmap.train"):
        T.load_data(dataclasses.replace(TINY, train_objects=(test_obj,)))
    with pytest.raises(ValueError, match="unseen hands are never trained on"):
        T.load_data(dataclasses.replace(TINY, train_hands=("sharpawave",)))


def test_hold_out_is_five_percent_of_each_pair(data):
    g = data.grasps[0]
    assert not set(g.train.tolist()) & set(g.val.tolist())
    assert len(g.train) + len(g.val) == len(g.q)
    for o in range(len(OBJECTS)):
        n = int(np.sum(g.obj == o))
        assert int(np.sum(g.obj[g.val] == o)) == max(1, round(0.05 * n))
    # Deterministic, and P_e(q*) matches kinematics on a row.
    again = fd.split_rows(g.obj, 0.05, 0, g.hand)
    np.testing.assert_array_equal(again[1], g.val)
    ref = kinematics.keypoints_world(data.hands[0].model, data.hands[0].keypoints, jnp.asarray(g.q[5]))
    np.testing.assert_allclose(g.p_star[5], ref, atol=1e-6)


def test_batch_shapes_and_targets(data):
    rows = jnp.asarray(data.grasps[0].train[:2])
    b = T.batch_for(data, 0, rows, jax.random.key(0), TINY)
    n = data.hands[0].n_keypoints
    assert b.fr0.shape == (2, n, 512) and b.fr_star.shape == (2, n, 512)
    assert b.prims.mu.shape == (2, 256, 3) and b.weights.shape == (2, n)
    # Contact weights are the hand's prior weights (mean 1, not uniform for a seen hand).
    assert float(b.weights[0].mean()) == pytest.approx(1.0, rel=1e-5)
    assert float(b.weights[0].std()) > 0.1
    # Some keypoint of a grasp is within a few sigma of a primitive; the q0 keypoints are not.
    m_star = jax.vmap(fields.field)(b.p_star, b.prims)
    m0 = jax.vmap(fields.field)(b.p0, b.prims)
    assert float(m_star.min()) < 5.0 and float(jnp.median(m0)) > float(jnp.median(m_star))


def test_loss_falls_on_a_fixed_batch(data):
    steps = 40
    state = T.init_state(jax.random.key(0), TINY, data, steps)
    batch = T.batch_for(data, 0, jnp.asarray(data.grasps[0].train[:2]), jax.random.key(1), TINY)
    cfg = T.model_config(TINY)
    losses = []
    for s in range(steps):
        state, m = T.train_step(state, batch, jax.random.key(s), cfg=cfg, steps=steps)
        losses.append(float(m["l_reg"]))
    assert np.all(np.isfinite(losses))
    assert np.mean(losses[-5:]) < 0.6 * np.mean(losses[:5])


def test_resume_after_stop_gives_the_same_losses(tmp_path):
    cfg = dataclasses.replace(TINY, epochs=6 * 2 / 284)      # 6 steps over barrett's 284 grasps
    full = T.train(cfg, tmp_path / "a", progress=False)
    assert full["step"] == 6
    part = T.train(dataclasses.replace(cfg, time_limit_s=1e-9), tmp_path / "b", progress=False)
    assert part["stopped"] == "time_limit" and part["step"] == 1
    part = T.train(dataclasses.replace(cfg, stop_at_step=3), tmp_path / "b", progress=False)
    assert part["stopped"] == "step_limit" and part["resumed_from"] == 1 and part["step"] == 3
    rest = T.train(cfg, tmp_path / "b", progress=False)
    assert rest["resumed_from"] == 3 and rest["step"] == 6 and rest["stopped"] is None
    read = lambda p: {r["step"]: r["l_reg"] for r in map(json.loads, open(p / "metrics.jsonl"))}
    a, b = read(tmp_path / "a"), read(tmp_path / "b")
    assert sorted(b) == [2, 4, 6]     # rows 2 and 4 span the stops, as in the unbroken run
    for s in (2, 4, 6):
        assert b[s] == pytest.approx(a[s], rel=1e-5)
    # A different model config refuses to resume the workdir.
    with pytest.raises(ValueError, match="different config"):
        T.train(dataclasses.replace(cfg, lr=2e-3), tmp_path / "b", progress=False)


def test_release_round_trip_and_bad_releases(tmp_path, data):
    cfg = dataclasses.replace(TINY, epochs=2 * 2 / 284)
    T.train(cfg, tmp_path / "run", progress=False)
    out = T.export_release(tmp_path / "run", tmp_path / "fm.msgpack")
    fm = T.load_release(out)
    assert fm.cfg == cfg and fm.meta["step"] == 2 and fm.meta["data_hash"] == data.data_hash
    assert fm.meta["hands"] == ["barrett"] and fm.meta["objects"] == list(OBJECTS)
    (tmp_path / "junk.msgpack").write_bytes(b"not a release")
    with pytest.raises(ValueError, match="not a field-model release"):
        T.load_release(tmp_path / "junk.msgpack")
    with pytest.raises(ValueError, match="is not a mango-field-model-v1 release"):
        T.load_release(assets.PACKAGE_DATA / "robot_encoder.msgpack")
    with pytest.raises(FileNotFoundError, match="make train"):
        T.load_release(tmp_path / "missing.msgpack")


def test_sigma_floor_thickens_the_training_primitives(data):
    thick = T.load_data(dataclasses.replace(TINY, data=dataclasses.replace(TINY.data, sigma_floor=0.002)))
    assert float(data.prims.sigma.min()) < 0.002 and float(thick.prims.sigma.min()) == pytest.approx(0.002)
    np.testing.assert_array_equal(np.asarray(thick.prims.sigma), np.maximum(np.asarray(data.prims.sigma), np.float32(0.002)))
    assert thick.data_hash != data.data_hash          # a run with another floor never resumes this one
    # the floor bounds the field's steepness along the normal: 5 mm off the face reads M <= 2.5
    j = int(jnp.argmin(data.prims.sigma[0, :, 0]))    # the thinnest plate of the first object
    p = data.prims.mu[0, j:j + 1] + 0.005 * data.prims.normal[0, j:j + 1]
    one = jax.tree_util.tree_map(lambda a: a[0], thick.prims)
    assert float(fields.field(p, one)[0, j]) <= 2.5 + 1e-4
    assert float(fields.field(p, jax.tree_util.tree_map(lambda a: a[0], data.prims))[0, j]) > 5.0


def test_config_errors_come_before_any_work(tmp_path):
    with pytest.raises(ValueError, match="batch_size must be > 0"):
        T.train(dataclasses.replace(TINY, batch_size=0), tmp_path / "x", progress=False)
    with pytest.raises(ValueError, match="stop_at_step=-1 must be >= 0"):
        T.train(dataclasses.replace(TINY, stop_at_step=-1), tmp_path / "x", progress=False)
    with pytest.raises(ValueError, match="valid: \\('mahalanobis', 'euclidean'\\)"):
        T.validate(dataclasses.replace(TINY, fields="cosine"))
    with pytest.raises(ValueError, match="sigma_floor=-0.001 must be >= 0"):
        T.validate(dataclasses.replace(TINY, data=dataclasses.replace(TINY.data, sigma_floor=-0.001)))
    with pytest.raises(ValueError, match="unknown config key 'net.width'"):
        config.apply_overrides(TINY, ["net.width=3"])
    assert not (tmp_path / "x").exists()


def test_two_devices_give_the_one_device_loss(tmp_path):
    """The data-parallel step (batch split over 2 forced CPU devices) computes the same loss."""
    script = f"""
import jax, jax.numpy as jnp, json
from mango_jax import config
from mango_jax.train import field as T
TINY = config.config_from_dict(json.loads({json.dumps(config.config_to_dict(TINY))!r}),
                               T.FieldTrainConfig)
data = T.load_data(TINY)
mesh = T._mesh()
state = T._replicate(T.init_state(jax.random.key(0), TINY, data, 10), mesh)
batch = T.batch_for(data, 0, jnp.asarray(data.grasps[0].train[:2]), jax.random.key(1), TINY)
batch = T._shard_batch(batch, mesh)
losses = []
for s in range(2):
    state, m = T.train_step(state, batch, jax.random.key(s), cfg=T.model_config(TINY), steps=10)
    losses.append(float(m["loss"]))
print(json.dumps(dict(n=jax.local_device_count(), losses=losses)))
"""
    env = dict(os.environ, JAX_PLATFORMS="cpu")
    out = {}
    for n in (1, 2):
        env["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={n}"
        r = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True,
                           cwd=os.path.dirname(os.path.dirname(__file__)), timeout=600)
        assert r.returncode == 0, r.stderr[-2000:]
        out[n] = json.loads(r.stdout.strip().splitlines()[-1])
    assert out[2]["n"] == 2
    np.testing.assert_allclose(out[2]["losses"], out[1]["losses"], rtol=1e-4)


def test_validation_batches_are_fixed_padded_and_counted_once(data):
    """val_batches (the run's validation and experiments/field_baselines.py read it): every
    validation row once, the last batch padded and masked, the same q0 draws every call; and
    evaluate's overall numbers are the grasp-weighted sums of its hands'."""
    cfg = dataclasses.replace(TINY, val_max=3)            # 3 rows in batches of 2: one padded
    a, b = list(T.val_batches(data, cfg)), list(T.val_batches(data, cfg))
    assert [m.tolist() for _, _, _, m in a] == [[True, True], [True, False]]
    np.testing.assert_array_equal(a[1][1].p_star[0], a[1][1].p_star[1])   # the pad repeats a row
    for (_, x, _, _), (_, y, _, _) in zip(a, b):
        np.testing.assert_array_equal(x.p0, y.p0)
    assert not np.allclose(a[0][1].p_star[0], a[0][1].p_star[1])
    params = T.init_state(jax.random.key(0), cfg, data, 10).params
    r = T.evaluate(params, data, cfg)
    assert r["barrett"]["grasps"] == r["all"]["grasps"] == 3
    assert r == T.evaluate(params, data, cfg)
    assert np.isfinite(r["all"]["l_reg"]) and r["all"]["l_reg"] == pytest.approx(r["barrett"]["l_reg"])


def test_z_tokens_switch_feeds_the_latent_to_the_robot_tokens(data):
    """net.z_tokens=true adds z to the robot tokens before the cross-attention: the context F~R
    then depends on z (off, the default and the release's, it does not); the model still trains
    and evaluates."""
    from mango_jax.nets import FieldNet
    batch = T.batch_for(data, 0, jnp.asarray(data.grasps[0].val[:2]), jax.random.key(1), TINY)
    fr0, p0 = batch.fr0[0], batch.p0[0]
    prims = jax.tree_util.tree_map(lambda x: x[0], batch.prims)
    z1, z2 = jnp.zeros(TINY.net.dz), jnp.ones(TINY.net.dz)
    for on in (False, True):
        cfg = dataclasses.replace(TINY, net=dataclasses.replace(TINY.net, z_tokens=on))
        params = T.init_state(jax.random.key(0), cfg, data, 10).params
        assert ("rob_z" in params["params"]) == on
        net = FieldNet(cfg.net)
        fo, c = net.apply(params, prims, method=FieldNet.encode_object)
        r1, _ = net.apply(params, fr0, p0, fo, c, z1, method=FieldNet.context)
        r2, _ = net.apply(params, fr0, p0, fo, c, z2, method=FieldNet.context)
        assert (float(jnp.abs(r1 - r2).max()) > 1e-4) == on
    assert np.isfinite(T.evaluate(params, data, cfg)["all"]["l_reg"])
