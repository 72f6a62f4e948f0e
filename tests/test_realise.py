"""Grasp realisation (paper Sec. III-F): the three losses against NumPy, the oracle realisation
from a real validation grasp's field, joint limits and mimic couplings (feasible_bounds,
project_q), and one compilation for every object. Committed hands, grasps and Gaussians."""
from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mango_jax import fields
from mango_jax.hands import handmodel
from mango_jax.dataset import field_data as fd

from tests.committed import round_q
from mango_jax.optim import realise as R

HAND = "barrett"          # the smallest committed hand: fastest FK on a CPU
OBJECTS = ("contactdb+alarm_clock", "contactdb+hammer", "contactdb+cube_medium", "ycb+banana")


@pytest.fixture(scope="module")
def hm():
    return handmodel.hand_model(HAND)


@pytest.fixture(scope="module")
def data(hm):
    prims = fd.load_primitives(list(OBJECTS))
    # the nominal set: the loss checks below were built on its first validation grasp
    hg = fd.load_hand_grasps(hm, list(OBJECTS), fd.FieldDataConfig(grasps="nominal"))
    return prims, hg


def _row_of(hg, obj: str, key: int) -> int:
    """The row of hg holding the committed grasp of ``obj`` with this key index in round 0."""
    q = round_q(HAND, obj, [key])[0]
    return int(np.flatnonzero(np.all(np.asarray(hg.q) == q, axis=1))[0])


def _one(prims, o):
    return jax.tree_util.tree_map(lambda a: a[o], prims)


def _np(ps):
    return jax.tree_util.tree_map(lambda a: np.asarray(a, np.float64), ps)


def _np_field(p, ps):
    d = p[:, None, :] - ps.mu[None]
    u = np.einsum("gji,ngj->ngi", ps.rot, d) / ps.sigma[None]
    return np.sqrt(np.sum(u * u, -1))


def _top_k(x, k):
    return np.sort(x)[::-1][:k].sum()


def test_losses_match_numpy(hm, data):
    prims, hg = data
    # the grasp these checks were built on (the set's first validation grasp before pairs were
    # re-kept robust first): alarm_clock, round 0, key index 220
    row = _row_of(hg, "contactdb+alarm_clock", 220)
    ps = _one(prims, int(hg.obj[row]))
    p_star = hg.p_star[row].astype(np.float64)
    q0 = jax.jit(handmodel.initial_q)(jax.random.key(0), hm, ps)
    p0 = np.asarray(jax.jit(handmodel.keypoints)(hm, q0), np.float64)
    n = _np(ps)
    w = np.asarray(hm.weights, np.float64)

    # L_guide: one-sided log-L1 of the field at q0 against M* of the grasp.
    m0, m_star = _np_field(p0, n), _np_field(p_star, n)
    ref = np.mean(w[:, None] * np.maximum(np.log1p(m0) - np.log1p(m_star), 0.0))
    got = float(R.guide_loss(jnp.asarray(m0, jnp.float32), jnp.asarray(m_star, jnp.float32), hm.weights))
    assert ref > 0.1
    assert got == pytest.approx(ref, rel=1e-4)
    # One-sided: a field below the target costs nothing, and the loss of the target is zero.
    assert float(R.guide_loss(jnp.asarray(m_star * 0.5), jnp.asarray(m_star), hm.weights)) == 0.0
    sym = np.mean(w[:, None] * np.abs(np.log1p(m0) - np.log1p(m_star)))
    assert ref < sym

    # L_pen: keypoints pushed 5 mm into the object along their nearest plate's normal.
    j = np.argmin(_np_field(p_star, n), 1)
    depth = np.linspace(0.0, 0.006, len(p_star))
    p_in = p_star - depth[:, None] * n.normal[j]
    m_in = _np_field(p_in, n)
    s = np.sum((p_in - n.mu[m_in.argmin(1)]) * n.normal[m_in.argmin(1)], 1)
    viol = np.maximum(-0.001 - s, 0.0)
    assert np.sum(viol > 0) > 20            # more violators than K: the top-K choice matters
    for k in (20, 5, 10_000):
        got = float(R.pen_loss(jnp.asarray(p_in, jnp.float32), ps, jnp.asarray(m_in, jnp.float32),
                               margin=-0.001, k=k))
        assert got == pytest.approx(_top_k(viol, k), rel=1e-3, abs=1e-6)
    assert _top_k(viol, 5) < _top_k(viol, 20) < viol.sum()
    # The nearest primitive follows the field passed in (Euclidean centres give other plates).
    m_e = np.linalg.norm(p_in[:, None] - n.mu[None], axis=-1)
    s_e = np.sum((p_in - n.mu[m_e.argmin(1)]) * n.normal[m_e.argmin(1)], 1)
    got_e = float(R.pen_loss(jnp.asarray(p_in, jnp.float32), ps, jnp.asarray(m_e, jnp.float32)))
    assert got_e == pytest.approx(_top_k(np.maximum(-0.001 - s_e, 0), 20), rel=1e-3, abs=1e-6)

    # L_self on the grasp's keypoints, at a margin that makes many pairs violate.
    ld = np.asarray(hm.link_dist)
    for eps, k in ((0.03, 20), (0.03, 3), (0.01, 20)):
        d = np.linalg.norm(p_star[:, None] - p_star[None], axis=-1)
        v = np.where(ld > 1, np.maximum(eps - d, 0.0), 0.0).max(1)
        got = float(R.self_loss(jnp.asarray(p_star, jnp.float32), hm.link_dist, eps=eps, k=k))
        assert got == pytest.approx(_top_k(v, k), rel=1e-4, abs=1e-7)
        if eps == 0.03:
            assert np.sum(v > 0) > 20 and _top_k(v, k) > 0
    # Keypoints on one link or adjacent links never count, however close: with every pair at
    # tree distance <= 1 the same keypoints cost nothing.
    assert np.all(np.diag(ld) == 0)
    assert float(R.self_loss(jnp.asarray(p_star, jnp.float32), jnp.ones_like(hm.link_dist), eps=0.03)) == 0.0


def test_loss_terms_combine_the_paper_weights(hm, data):
    prims, hg = data
    row = int(hg.val[1])
    ps = _one(prims, int(hg.obj[row]))
    m_star = fields.field(jnp.asarray(hg.p_star[row]), ps)
    q0 = jax.jit(handmodel.initial_q)(jax.random.key(1), hm, ps)
    cfg = R.RealiseConfig()
    terms = jax.jit(R.loss_terms, static_argnames="cfg")
    t = terms(hm, ps, m_star, q0, cfg)
    assert float(t["loss"]) == pytest.approx(50 * float(t["guide"]) + 60 * float(t["pen"])
                                             + 10 * float(t["self"]), rel=1e-5)
    assert (cfg.lambda_guide, cfg.lambda_pen, cfg.lambda_self) == (50.0, 60.0, 10.0)
    assert (cfg.pen_margin, cfg.pen_k, cfg.self_eps, cfg.self_k) == (-0.001, 20, 0.01, 20)
    # At the grasp itself the guidance vanishes.
    t_star = terms(hm, ps, m_star, jnp.asarray(hg.q[row]), cfg)
    assert float(t_star["guide"]) < 1e-5 < float(t["guide"])
    with pytest.raises(ValueError, match="field"):
        R.realise(hm, ps, m_star, q0, dataclasses.replace(cfg, field="cosine"))


def test_realise_from_true_field_approaches_the_grasp(hm, data):
    """Oracle realisation of real validation grasps (one per object, 4 starts each): the energy
    and the guidance fall in every run, the keypoints end closer to the true grasp than the starts
    were, and on the cube the lowest-energy run recovers the grasp to within 5 mm. (From a random
    start the optimiser recovers about a third of the grasps: realise_oracle.md.)"""
    prims, hg = data
    k = 4
    rows = np.repeat([hg.val[hg.obj[hg.val] == o][0] for o in range(len(OBJECTS))], k)
    ps = jax.tree_util.tree_map(lambda a: a[jnp.asarray(hg.obj[rows])], prims)
    p_star = jnp.asarray(hg.p_star[rows])
    m_star = jax.vmap(fields.field)(p_star, ps)
    keys = jax.random.split(jax.random.key(0), len(rows))
    q0 = jax.jit(jax.vmap(lambda kk, pr: handmodel.initial_q(kk, hm, pr)))(keys, ps)
    cfg = dataclasses.replace(R.RealiseConfig(), steps=120)
    q, info = R.realise_batch(hm, ps, m_star, q0, cfg)
    kp = jax.jit(jax.vmap(lambda x: handmodel.keypoints(hm, x)))
    err0 = 1e3 * np.linalg.norm(kp(q0) - p_star, axis=-1).mean(-1)
    err = 1e3 * np.linalg.norm(kp(q) - p_star, axis=-1).mean(-1)
    g0 = np.asarray(jax.jit(jax.vmap(lambda pr, m, x: R.loss_terms(hm, pr, m, x, cfg)["guide"]))(ps, m_star, q0))
    g = np.asarray(info["guide"])
    assert info["loss_trace"].shape == (len(rows), cfg.steps)
    assert np.all(g < g0) and g.mean() < 0.7 * g0.mean()
    assert np.all(np.asarray(info["loss"]) < np.asarray(info["loss0"]))
    assert err0.min() > 50 and err.mean() < 0.8 * err0.mean()
    split = lambda a: jax.tree_util.tree_map(lambda x: jnp.swapaxes(jnp.reshape(x, (-1, k) + x.shape[1:]), 0, 1), a)
    qb, ib = R.best_of(split(q), split(info))                      # [objects, Q]
    err_b = 1e3 * np.linalg.norm(kp(qb) - p_star[::k], axis=-1).mean(-1)
    cube = OBJECTS.index("contactdb+cube_medium")
    assert err_b[cube] < 5.0
    assert float(ib["loss"][cube]) < 2.0
    lo, hi = np.asarray(hm.q_lower), np.asarray(hm.q_upper)
    assert np.all((np.asarray(q)[:, 6:] >= lo[6:]) & (np.asarray(q)[:, 6:] <= hi[6:]))
    assert np.all(np.isfinite(np.asarray(q)))


def _mimic_hand(hm):
    """barrett with made-up couplings (no committed hand has mimic joints): qpos 8 follows 7,
    10 follows 9 and 11 follows 10 (a chain, listed before its leader's own coupling), with
    gains and offsets that make each leader's feasible interval tighter than its own limits."""
    return dataclasses.replace(hm, mimic=((8, 7, -0.3, -0.9), (11, 10, 0.5, -0.2), (10, 9, -0.9, 0.3)))


def _assert_coupled(q):
    np.testing.assert_allclose(q[:, 8], -0.3 * q[:, 7] - 0.9, atol=1e-6)
    np.testing.assert_allclose(q[:, 10], -0.9 * q[:, 9] + 0.3, atol=1e-6)
    np.testing.assert_allclose(q[:, 11], 0.5 * q[:, 10] - 0.2, atol=1e-6)


def test_feasible_bounds_match_brute_force(hm):
    mh = _mimic_hand(hm)
    lo, hi = map(np.asarray, handmodel.feasible_bounds(mh))
    ql, qu = np.asarray(hm.q_lower, np.float64), np.asarray(hm.q_upper, np.float64)
    assert np.all(np.isinf(lo[:6])) and np.all(np.isinf(hi[:6]))
    np.testing.assert_array_equal(lo[[6, 12, 13]], ql[[6, 12, 13]])   # unconstrained joints
    # Brute force: leader values whose followers (chains composed) stay inside their limits.
    for leader, chain in ((7, [(8, -0.3, -0.9)]), (9, [(10, -0.9, 0.3), (11, -0.45, -0.05)])):
        x = np.linspace(ql[leader], qu[leader], 20001)
        ok = np.ones_like(x, bool)
        for f, a, b in chain:
            y = a * x + b
            ok &= (y >= ql[f]) & (y <= qu[f])
        assert ok.any() and not ok.all()          # the couplings bind
        step = x[1] - x[0]
        assert lo[leader] == pytest.approx(x[ok].min(), abs=1.5 * step)
        assert hi[leader] == pytest.approx(x[ok].max(), abs=1.5 * step)
        assert ql[leader] <= lo[leader] < hi[leader] <= qu[leader]
    for bad in ((8, 7, 0.0, 99.0), (8, 7, -0.8, 1.0)):     # constant / affine, never feasible
        with pytest.raises(ValueError, match="mimic"):
            handmodel.feasible_bounds(dataclasses.replace(hm, mimic=(bad,)))


def test_projection_keeps_limits_and_couplings(hm):
    mh = _mimic_hand(hm)
    ql, qu = np.asarray(hm.q_lower), np.asarray(hm.q_upper)
    span = qu - ql
    q = jax.random.uniform(jax.random.key(2), (4096, hm.nq), minval=ql - 0.5 * span,
                           maxval=qu + 0.5 * span)
    p = np.asarray(jax.jit(lambda x: handmodel.project_q(mh, x))(q))
    assert np.all((p[:, 6:] >= ql[6:] - 1e-6) & (p[:, 6:] <= qu[6:] + 1e-6))
    _assert_coupled(p)
    np.testing.assert_array_equal(p[:, :6], np.asarray(q)[:, :6])      # the wrist is free
    np.testing.assert_allclose(np.asarray(handmodel.project_q(mh, jnp.asarray(p))), p, atol=1e-6)
    # Without the leader bound a follower would leave its limits: clip + apply_mimic does.
    naive = np.asarray(handmodel.clip_q(mh, q))
    assert np.any((naive[:, 8] < ql[8] - 1e-3) | (naive[:, 8] > qu[8] + 1e-3))


def test_realise_keeps_limits_and_couplings_with_mimic(hm, data):
    prims, hg = data
    mh = _mimic_hand(hm)
    row = int(hg.val[2])
    ps = _one(prims, int(hg.obj[row]))
    m_star = fields.field(jnp.asarray(hg.p_star[row]), ps)
    keys = jax.random.split(jax.random.key(5), 2)
    q0 = jax.jit(jax.vmap(lambda k: handmodel.initial_q(k, mh, ps)))(keys)
    q0 = q0.at[:, 7].set(hm.q_upper[7])             # start outside the feasible set
    q, info = R.realise_batch(mh, ps, jnp.stack([m_star, m_star]), q0,
                              dataclasses.replace(R.RealiseConfig(), steps=8))
    q = np.asarray(q)
    ql, qu = np.asarray(hm.q_lower), np.asarray(hm.q_upper)
    assert np.all((q[:, 6:] >= ql[6:] - 1e-6) & (q[:, 6:] <= qu[6:] + 1e-6))
    _assert_coupled(q)
    assert np.all(np.isfinite(np.asarray(info["loss"])))


def test_one_compilation_serves_every_object(hm, data):
    prims, hg = data
    cfg = dataclasses.replace(R.RealiseConfig(), steps=4)

    def batch(objs, key):
        ps = jax.tree_util.tree_map(lambda a: a[jnp.asarray(objs)], prims)
        rows = [int(hg.val[hg.obj[hg.val] == o][0]) for o in objs]
        m = jax.vmap(fields.field)(jnp.asarray(hg.p_star[rows]), ps)
        q0 = jax.jit(jax.vmap(lambda k, pr: handmodel.initial_q(k, hm, pr)))(jax.random.split(key, len(objs)), ps)
        return ps, m, q0

    a, b = batch([0, 1], jax.random.key(0)), batch([2, 3], jax.random.key(1))
    n0 = R.realise_batch._cache_size()
    qa, _ = R.realise_batch(hm, *a, cfg)
    n1 = R.realise_batch._cache_size()
    qb, _ = R.realise_batch(hm, *b, cfg)
    assert n1 == n0 + 1 and R.realise_batch._cache_size() == n1
    assert not np.allclose(np.asarray(qa), np.asarray(qb))
    # The vmapped batch over two objects is each object's own realisation.
    one = jax.jit(lambda pr, m, q: R.realise(hm, pr, m, q, cfg)[0])
    for i in range(2):
        np.testing.assert_allclose(np.asarray(qb[i]), np.asarray(one(_one(b[0], i), b[1][i], b[2][i])),
                                   atol=1e-4)


def test_best_of_keeps_the_lowest_energy_restart():
    q = jnp.arange(3 * 2 * 4, dtype=jnp.float32).reshape(3, 2, 4)          # [K, B, Q]
    info = dict(loss=jnp.array([[3.0, 1.0], [2.0, 5.0], [4.0, 0.5]]),
                loss_trace=jnp.arange(3 * 2 * 5, dtype=jnp.float32).reshape(3, 2, 5))
    qb, ib = R.best_of(q, info)
    np.testing.assert_array_equal(np.asarray(qb), np.asarray(q)[[1, 2], [0, 1]])
    np.testing.assert_array_equal(np.asarray(ib["loss"]), [2.0, 0.5])
    np.testing.assert_array_equal(np.asarray(ib["loss_trace"]), np.asarray(info["loss_trace"])[[1, 2], [0, 1]])


def test_keypoint_targets_read_the_points_back(hm, data):
    """A row of the true field pins its keypoint down. From M* of real validation grasps (one per
    object): with the release's 8 mm sigma floor keypoint_targets returns P(q*) to within 0.1 mm
    for 90% of the keypoints; on the fitted thin plates it fails where coplanar plates leave a
    point undetermined (most of the cube's), and its misfit says which: every point of misfit
    < 1e-6 is within 0.1 mm and no other is. Another grasp's field gives that grasp's points.
    One residual form does the work of both: the log form with the floor, the relative one on the
    thin plates (where the log form alone recovers few points)."""
    prims, hg = data
    rows = [hg.val[hg.obj[hg.val] == o][0] for o in range(len(OBJECTS))]
    fn = jax.jit(R.keypoint_targets, static_argnames=("residual",))
    exact_thin, single = [], {0.008: [], 0.0: []}
    for floor in (0.008, 0.0):
        for r in rows:
            ps = _one(fields.with_sigma_floor(prims, floor), int(hg.obj[r]))
            p_star = jnp.asarray(hg.p_star[r])
            m_star = fields.field(p_star, ps)
            t, resid = fn(m_star, ps)
            assert t.shape == p_star.shape and resid.shape == (hm.n_keypoints,)
            exact = np.linalg.norm(np.asarray(t) - np.asarray(p_star), axis=-1) < 1e-4
            np.testing.assert_array_equal(exact, np.asarray(resid) < 1e-6)
            if floor:
                assert exact.mean() > 0.9, (OBJECTS[int(hg.obj[r])], exact.mean())
            else:
                exact_thin.append(exact.mean())
            for form in ("log", "relative"):
                t1, _ = fn(m_star, ps, residual=form)
                e1 = np.linalg.norm(np.asarray(t1) - np.asarray(p_star), axis=-1) < 1e-4
                single[floor].append((form, e1.mean() - exact.mean()))
    assert min(exact_thin) < 0.2 and max(exact_thin) > 0.9, exact_thin
    worst = lambda floor, form: min(d for f, d in single[floor] if f == form)
    assert worst(0.008, "log") > -0.02 and worst(0.0, "relative") > -0.02, single
    assert worst(0.0, "log") < -0.5, single
    with pytest.raises(ValueError, match="residual"):
        R.keypoint_targets(m_star, ps, residual="square")
    with pytest.raises(ValueError, match="target_residual"):
        R.RealiseConfig(target_residual="square").validate()
    # the targets follow the field: a second grasp on the same object gives its own points
    o = int(hg.obj[rows[0]])
    second = hg.val[hg.obj[hg.val] == o][1]
    ps = _one(fields.with_sigma_floor(prims, 0.008), o)
    t, _ = fn(fields.field(jnp.asarray(hg.p_star[second]), ps), ps)
    d = lambda r: np.linalg.norm(np.asarray(t) - hg.p_star[r], axis=-1)
    assert np.mean(d(second) < 1e-4) > 0.9 and np.median(d(rows[0])) > 0.01


def test_targets_stage_recovers_grasps_from_far_starts(hm, data):
    """From uniform starts 10-20 cm away (keypoint error), the targets stage alone (inverse
    kinematics towards the points read from M*, 8 mm floor) brings the hand onto the true grasp: median
    keypoint error below 5 mm over one validation grasp per object, where the energy alone
    ends tens of mm away (realise_oracle.md), and the joints stay inside their limits."""
    prims, hg = data
    rows = np.asarray([hg.val[hg.obj[hg.val] == o][0] for o in range(len(OBJECTS))])
    ps = jax.tree_util.tree_map(lambda a: a[jnp.asarray(hg.obj[rows])], fields.with_sigma_floor(prims, 0.008))
    p_star = jnp.asarray(hg.p_star[rows])
    m_star = jax.vmap(fields.field)(p_star, ps)
    keys = jax.random.split(jax.random.key(3), len(rows))
    q0 = jax.jit(jax.vmap(lambda kk, pr: handmodel.initial_q(kk, hm, pr)))(keys, ps)
    cfg = dataclasses.replace(R.RealiseConfig(), steps=0, target_steps=400)
    q, info = R.realise_batch(hm, ps, m_star, q0, cfg)
    kp = jax.jit(jax.vmap(lambda x: handmodel.keypoints(hm, x)))
    err0 = 1e3 * np.linalg.norm(kp(q0) - p_star, axis=-1).mean(-1)
    err = 1e3 * np.linalg.norm(kp(q) - p_star, axis=-1).mean(-1)
    assert err0.min() > 50
    assert np.median(err) < 5.0, err
    assert np.all(np.asarray(info["target_rms"]) < 0.05)
    lo, hi = np.asarray(hm.q_lower), np.asarray(hm.q_upper)
    assert np.all((np.asarray(q)[:, 6:] >= lo[6:]) & (np.asarray(q)[:, 6:] <= hi[6:]))
    # The paper's energy after it drifts off the grasp (its L_pen is not 0 at q*); the pull
    # towards the targets (lambda_target) keeps it there.
    errs = {}
    for lam in (0.0, 300.0):
        c = dataclasses.replace(cfg, steps=60, lambda_target=lam)
        qe, _ = R.realise_batch(hm, ps, m_star, q0, c)
        errs[lam] = 1e3 * np.linalg.norm(kp(qe) - p_star, axis=-1).mean(-1)
    assert np.median(errs[300.0]) < 0.5 * np.median(errs[0.0]), errs
