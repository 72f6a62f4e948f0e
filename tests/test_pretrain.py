"""Robot-encoder pretraining: loss formulas, encoder structure, sampler, training loop, resume."""
from __future__ import annotations

import json

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from mango_jax import assets, hands
from mango_jax.hands import kinematics
from mango_jax.nets import robot_encoder as R
from mango_jax.train import pretrain as P

TINY = P.PretrainConfig(
    encoder=R.EncoderConfig(k=8, widths=(16, 16, 32), dim=32),
    decoder=R.DecoderConfig(hidden=(64, 32)),
    batch_size=4, lr=1e-3, train_hands=("barrett",), log_every=5, ckpt_every=4)


# ------------------------------------------------------------------------------ loss formulas

def test_morph_loss_hand_worked():
    # Three keypoints on the x axis at 0, 1, 3 m: d = [[0,1,3],[1,0,2],[3,2,0]].
    p1 = jnp.array([[0.0, 0, 0], [1, 0, 0], [3, 0, 0]])
    t1, t2, t3 = np.tanh(1.0), np.tanh(2.0), np.tanh(3.0)   # 0.76159, 0.96403, 0.99505
    # Geometry term log(tanh d_ij / max_k tanh d_ik + delta_ij); the diagonal is log(0 + 1) = 0.
    geo = np.log(np.array([[1.0, t1 / t3, t3 / t3],
                           [t1 / t2, 1.0, t2 / t2],
                           [t3 / t3, t2 / t3, 1.0]]))
    # Descriptors [1,0], [1,1], [0,1] in both configurations (norms do not matter): cosines
    # S = [[1, c, 0], [c, 1, c], [0, c, 1]] with c = 1/sqrt(2).
    phi = jnp.array([[1.0, 0], [1, 1], [0, 1]])
    c = 1 / np.sqrt(2)
    s = np.array([[1, c, 0], [c, 1, c], [0, c, 1]])
    z_expected = geo + s / 0.1
    np.testing.assert_allclose(R.morph_logits(phi, 3.0 * phi, p1, 0.1), z_expected, rtol=1e-5,
                               atol=1e-5)
    # Row 0: z = [10, log(t1/t3) + 7.0711, 0] -> -10 + log(e^10 + e^6.8036 + e^0), etc.
    rows = [-z_expected[i, i] + np.log(np.sum(np.exp(z_expected[i]))) for i in range(3)]
    assert rows[0] == pytest.approx(-10 + np.log(np.exp(10) + np.exp(np.log(t1 / t3) + 10 * c) + 1))
    np.testing.assert_allclose(R.morph_loss(phi, phi, p1, 0.1), sum(rows), rtol=1e-5)
    # Batched input gives one loss per pair.
    both = R.morph_loss(jnp.stack([phi, phi]), jnp.stack([phi, phi]), jnp.stack([p1, p1]))
    np.testing.assert_allclose(both, [sum(rows)] * 2, rtol=1e-5)


def test_morph_logits_use_configuration_1_geometry_only():
    # Moving configuration-2 points cannot change z (d_ij is measured in configuration 1), and
    # nearby negatives are down-weighted: same S, the closer negative gets the smaller logit.
    p1 = jnp.array([[0.0, 0, 0], [0.01, 0, 0], [0.2, 0, 0]])
    phi = jnp.eye(3)
    z = np.asarray(R.morph_logits(phi, phi, p1))
    assert z[0, 1] < z[0, 2]
    assert z[0, 1] == pytest.approx(np.log(np.tanh(0.01) / np.tanh(0.2)), rel=1e-5)


def test_kin_loss_hand_worked():
    p1 = jnp.array([[0.0, 0, 0], [1, 0, 0]])
    p1_hat = jnp.array([[0.0, 0, 0.1], [1, 0.2, 0]])          # squared errors 0.01, 0.04
    p2 = jnp.zeros((2, 3))
    p2_hat = jnp.array([[0.3, 0, 0], [0, 0, 0]])               # squared errors 0.09, 0
    w = jnp.array([0.5, 1.5])
    # 0.5 * (0.01 + 0.09) + 1.5 * (0.04 + 0) = 0.05 + 0.06 = 0.11
    assert float(R.kin_loss(p1_hat, p1, p2_hat, p2, w)) == pytest.approx(0.11, rel=1e-6)


def test_contact_weights():
    np.testing.assert_array_equal(R.contact_weights(None, 4), np.ones(4, np.float32))
    # c + 0.1 = [0.1, 0.5, 1.0, 0.4], mean 0.5 -> w = [0.2, 1.0, 2.0, 0.8]
    np.testing.assert_allclose(R.contact_weights(np.array([0.0, 0.4, 0.9, 0.3]), 4),
                               [0.2, 1.0, 2.0, 0.8], rtol=1e-6)
    with pytest.raises(ValueError, match=r"shape \[K\]"):
        R.contact_weights(np.zeros(3), 4)
    with pytest.raises(ValueError, match="in \\[0, 1\\]"):
        R.contact_weights(np.array([0.0, 2.0]), 2)


def test_match_ranks_hand_worked():
    # phi2 = [e0, e1, e2]; keypoint 0 -> e0 (rank 1), keypoint 1 -> mostly e2 (partner e1 is 2nd),
    # keypoint 2 -> -e2 (partner is the least similar of 3: rank 3).
    phi2 = jnp.eye(3)
    phi1 = jnp.array([[1.0, 0, 0], [0, 0.5, 1.0], [0.1, 0.2, -1.0]])
    np.testing.assert_array_equal(R.match_ranks(phi1, phi2), [1, 2, 3])


# ------------------------------------------------------------------------------ structure

@pytest.fixture(scope="module")
def allegro():
    return hands.load_hand("allegro")


def _c_keypoints(hand, q):
    """Reference keypoints from MuJoCo's C forward kinematics. q [Q] -> [K, 3]."""
    m = hand.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    b = np.asarray(hand.keypoints.body)
    return d.xpos[b] + np.einsum("kij,kj->ki", d.xmat[b].reshape(-1, 3, 3), hand.keypoints.local)


def test_chain_index_matches_mujoco_kinematics(allegro):
    # A joint is in keypoint i's chain iff moving that joint alone moves keypoint i (MuJoCo C FK).
    m = allegro.mj_model
    chain = R.chain_index(m.body_parentid, m.jnt_bodyid, m.jnt_qposadr, allegro.keypoints.body,
                          6, 8)
    q0 = 0.5 * (allegro.q_lower + allegro.q_upper)
    base = _c_keypoints(allegro, q0)
    for a in range(6, allegro.nq):
        q = q0.copy()
        q[a] += 0.1
        moved = np.linalg.norm(_c_keypoints(allegro, q) - base, axis=1) > 1e-7
        np.testing.assert_array_equal(moved, np.any(chain == a, axis=1), err_msg=f"qpos {a}")
    depth = (chain >= 0).sum(1)
    assert depth.max() == 4 and depth.min() == 0          # fingertips: 4 joints; palm: none
    with pytest.raises(ValueError, match="chain_depth"):
        R.chain_index(m.body_parentid, m.jnt_bodyid, m.jnt_qposadr, allegro.keypoints.body, 6, 3)
    # The default depth fits every converted hand, the unseen one included.
    for name in hands.list_hands():
        h = hands.load_hand(name)
        hm = h.mj_model
        c = R.chain_index(hm.body_parentid, hm.jnt_bodyid, hm.jnt_qposadr, h.keypoints.body, 6,
                          R.DecoderConfig().chain_depth)
        assert (c >= 0).sum(1).max() >= 2, name


@pytest.fixture(scope="module")
def allegro_points(allegro):
    q = np.asarray(kinematics.sample_q(jax.random.key(3), allegro, (2,)))
    return np.stack([_c_keypoints(allegro, qi) for qi in q]).astype(np.float32)   # [2, K, 3]


def test_encoder_permutation_equivariant_and_translation_invariant(allegro_points):
    enc = R.RobotEncoder(TINY.encoder)
    pts = jnp.asarray(allegro_points)
    params = enc.init(jax.random.key(0), pts)
    phi = enc.apply(params, pts)
    assert phi.shape == (2, 256, 32) and np.all(np.isfinite(phi))
    perm = np.random.default_rng(0).permutation(256)
    phi_perm = enc.apply(params, pts[:, perm])
    np.testing.assert_allclose(phi_perm, phi[:, perm], atol=1e-5)
    # Descriptors are not constant (the test above would pass trivially for a constant map).
    assert float(jnp.std(phi[0], axis=0).mean()) > 1e-2
    # Centring: a translated hand gets the same descriptors.
    np.testing.assert_allclose(enc.apply(params, pts + jnp.array([0.3, -0.2, 0.1])), phi,
                               atol=1e-4)
    with pytest.raises(ValueError, match=r"\[..., K, 3\]"):
        enc.apply(params, pts[..., :2])


def test_sampler_matches_mjx_keypoints_and_palm_frame():
    hand = hands.load_hand("barrett")
    sampler = P.make_sampler(hand, TINY)
    key = jax.random.key(7)
    batch = sampler(key)
    k = hand.keypoints.body.shape[0]
    assert batch.p1.shape == (4, k, 3) and batch.code2.shape == (4, k, 8, 4)
    # The sampler draws q = sample_q(key, hand, (2, B)): recompute with MuJoCo's C FK.
    q = np.asarray(kinematics.sample_q(key, hand, (2, 4)))
    for i in range(4):
        np.testing.assert_allclose(batch.p1[i], _c_keypoints(hand, q[0, i]), atol=1e-5)
        np.testing.assert_allclose(batch.p2[i], _c_keypoints(hand, q[1, i]), atol=1e-5)
    # Keypoints on the palm body sit at their body-frame position in the palm frame.
    on_palm = np.asarray(hand.keypoints.body) == 1
    assert on_palm.any()
    local = np.einsum("bji,bkj->bki", batch.palm1.rot, batch.p1 - batch.palm1.pos[:, None])
    np.testing.assert_allclose(local[:, on_palm], np.broadcast_to(
        hand.keypoints.local[on_palm], local[:, on_palm].shape), atol=1e-5)
    # The wrist pose varies between pairs, and configurations 1 and 2 differ.
    assert np.std(np.asarray(batch.palm1.pos), axis=0).min() > 0.05
    assert float(jnp.abs(batch.p1 - batch.p2).max()) > 0.05
    # L_kin weights come from the hand's contact prior (graspdata stage) when it exists.
    prior = hands.contact_prior(hand)
    np.testing.assert_allclose(batch.weights, R.contact_weights(prior, k), rtol=1e-6)
    if prior is not None:
        assert abs(float(np.mean(batch.weights)) - 1) < 1e-5 and np.ptp(batch.weights) > 0.5
    # DRO-style pairs: q2's wrist orientation is within pair_max_angle of q1's.
    cfg = P.apply_overrides(TINY, ["pair_max_angle=0.5"])
    b2 = P.make_sampler(hand, cfg)(key)
    rel = np.einsum("bji,bjk->bik", b2.palm1.rot, b2.palm2.rot)          # R1^T R2
    angle = np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1))
    assert angle.max() <= 0.5 + 1e-3 and angle.max() > 0.05
    np.testing.assert_allclose(b2.p1, batch.p1, atol=1e-6)   # configuration 1 is unchanged


def test_training_hands_come_from_split_and_refuse_unseen():
    assert P.training_hands(P.PretrainConfig()) == P.split_hands("seen")
    unseen = P.split_hands("unseen")
    assert unseen and not set(unseen) & set(P.split_hands("seen"))
    with pytest.raises(ValueError, match="unseen hands must never"):
        P.training_hands(P.PretrainConfig(train_hands=(unseen[0],)))


def test_config_overrides():
    cfg = P.apply_overrides(P.PretrainConfig(), {"steps": "12", "no_kin": "true",
                                                 "encoder.widths": "8,16", "lr": "3e-4"})
    assert (cfg.steps, cfg.no_kin, cfg.encoder.widths, cfg.lr) == (12, True, (8, 16), 3e-4)
    assert P.config_from_dict(json.loads(json.dumps(P.config_to_dict(cfg)))) == cfg
    with pytest.raises(ValueError, match="unknown config key 'encoder.kk'"):
        P.apply_overrides(cfg, ["encoder.kk=3"])
    with pytest.raises(ValueError, match="cannot read"):
        P.apply_overrides(cfg, ["no_kin=maybe"])


# ------------------------------------------------------------------------------ training

@pytest.fixture(scope="module")
def barrett_batch():
    return P.make_sampler(hands.load_hand("barrett"), TINY)(jax.random.key(11))


def test_no_kin_switch_cuts_kinematic_gradient_to_encoder(barrett_batch):
    params = P.init_params(jax.random.key(0), TINY, 256)
    no_kin = P.apply_overrides(TINY, ["no_kin=true"])

    @jax.jit
    def all_grads(params, batch):
        def morph_only(pe):
            phi = R.RobotEncoder(TINY.encoder).apply(pe, jnp.concatenate([batch.p1, batch.p2]))
            return R.morph_loss(phi[:4], phi[4:], batch.p1).mean()
        full = jax.grad(lambda p: P.loss_fn(p, batch, TINY)[0])(params)
        nokin = jax.grad(lambda p: P.loss_fn(p, batch, no_kin)[0])(params)
        return full, nokin, jax.grad(morph_only)(params["encoder"])

    g_full, g_nokin, g_morph = all_grads(params, barrett_batch)
    flat = lambda t: np.concatenate([np.ravel(x) for x in jax.tree_util.tree_leaves(t)])
    # no_kin: the encoder's gradient is exactly that of L_morph; with L_kin it is not.
    np.testing.assert_allclose(flat(g_nokin["encoder"]), flat(g_morph), rtol=1e-4, atol=1e-6)
    assert np.abs(flat(g_full["encoder"]) - flat(g_morph)).max() > 1e-4
    # The decoder (probe) is trained the same way in both modes.
    np.testing.assert_allclose(flat(g_nokin["decoder"]), flat(g_full["decoder"]), rtol=1e-4,
                               atol=1e-6)


def test_few_steps_lower_the_loss(tmp_path, barrett_batch):
    cfg = P.apply_overrides(TINY, ["steps=30", "ckpt_every=30"])
    loss = jax.jit(lambda p: P.loss_fn(p, barrett_batch, cfg)[1])
    before = loss(P.init_state(jax.random.split(jax.random.key(cfg.seed))[0], cfg, 256).params)
    summary = P.train(cfg, tmp_path / "run", progress=False)
    _, params, step = P.load_checkpoint(tmp_path / "run")
    after = loss(params)
    assert step == summary["step"] == 30
    # Held-out batch (not in the training stream): both terms go down.
    assert float(after["loss"]) < 0.97 * float(before["loss"])
    assert float(after["l_morph"]) < float(before["l_morph"])
    assert float(after["l_kin"]) < float(before["l_kin"])
    lines = (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()
    assert len(lines) == 6 and json.loads(lines[-1])["step"] == 30
    assert json.loads((tmp_path / "run" / "config.json").read_text())["steps"] == 30


def test_killed_run_resumes_from_checkpoint(tmp_path):
    n = 4
    cfg_n = P.apply_overrides(TINY, [f"steps={n}"])
    cfg_2n = P.apply_overrides(TINY, [f"steps={2 * n}"])
    # Run 1 stops ("is killed") after N steps; its last checkpoint is at N.
    P.train(cfg_n, tmp_path / "a", progress=False)
    _, params_n, step_n = P.load_checkpoint(tmp_path / "a")
    assert step_n == n
    # Rerun with 2N: starts from step N, not from scratch.
    summary = P.train(cfg_2n, tmp_path / "a", progress=False)
    assert summary["resumed_from"] == n and summary["step"] == 2 * n
    _, params_resumed, step = P.load_checkpoint(tmp_path / "a")
    assert step == 2 * n
    # Same as an uninterrupted 2N run: params and optimiser state were restored, and the data
    # stream continued where it stopped.
    P.train(cfg_2n, tmp_path / "b", progress=False)
    _, params_straight, _ = P.load_checkpoint(tmp_path / "b")
    for x, y in zip(jax.tree_util.tree_leaves(params_resumed),
                    jax.tree_util.tree_leaves(params_straight)):
        np.testing.assert_allclose(x, y, rtol=1e-5, atol=1e-6)
    # ...and training did move the params away from step N.
    diff = max(float(jnp.abs(x - y).max()) for x, y in zip(
        jax.tree_util.tree_leaves(params_n), jax.tree_util.tree_leaves(params_resumed)))
    assert diff > 1e-4
    # A different model config in the same workdir is refused.
    with pytest.raises(ValueError, match="different config"):
        P.train(P.apply_overrides(cfg_2n, ["encoder.dim=16"]), tmp_path / "a", progress=False)
    # Release export round trip.
    out = P.export_release(tmp_path / "a", tmp_path / "enc.msgpack")
    cfg_r, params_r = P.load_release(out)
    assert cfg_r == cfg_2n
    for x, y in zip(jax.tree_util.tree_leaves(params_r), jax.tree_util.tree_leaves(params_resumed)):
        np.testing.assert_array_equal(x, y)


def test_evaluate_reports_per_hand_metrics():
    params = P.init_params(jax.random.key(0), TINY, 256)
    res = P.evaluate(params, TINY, ["barrett"], n_pairs=4)
    m = res["barrett"]
    assert 0.0 <= m["top1"] <= 1.0 and 1.0 <= m["mean_rank"] <= m["K"] == 256
    assert np.isfinite(m["recon_mm"]) and m["recon_mm"] > 0 and m["pairs"] == 4
    # An untrained encoder is far from perfect matching.
    assert m["mean_rank"] > 5 and m["top1"] < 0.5
    # Same seed, same pairs: evaluate is deterministic.
    assert P.evaluate(params, TINY, ["barrett"], n_pairs=4) == res
    table = P.format_table({"init": res})
    assert "barrett" in table and table.count("\n") == 2


@pytest.mark.parametrize("release", ["robot_encoder.msgpack", "robot_encoder_nokin.msgpack"])
def test_committed_release_matches_keypoints_far_above_chance(release):
    """The committed encoders load on this machine and still do what RESULTS.md says: on the
    zero-shot hand, most keypoints' partners rank near the top (chance: top-1 1/256, rank 128.5)."""
    path = assets.package_data(release)
    cfg, params = P.load_release(path)
    assert cfg.no_kin == ("nokin" in release)
    m = P.evaluate(params, cfg, ["sharpawave"], n_pairs=4)["sharpawave"]
    assert m["top1"] > 0.1 and m["mean_rank"] < 30, m
