"""Robust success (sim.evaluate_robust, sim/variants.py) on the real hands and objects.

Each variant changes exactly what it says in the compiled model; robust = nominal AND every
variant; a nominal failure is never robust; data-only variants share the nominal MJX compilation
and MJX gives C's labels under one of them.
"""
import dataclasses
import os

import mujoco
import numpy as np
import pytest

from mango_jax import hands, objects, sim
from mango_jax.sim import hand_hulls, mjx_batch, variants
from mango_jax.sim import robust as robust_mod

from tests.committed import round_q

HAND = "barrett"
OBJ_SHAPES = "ycb+mustard_bottle"     # 8 hulls nominally, 16 in the fine decomposition
ROBUST_OBJ = "contactdb+alarm_clock"
# Committed barrett grasps of alarm_clock, all nominal successes, by their key index in the
# round they came from (round 0; pair files may be re-kept in another order). C path (2-core CPU), object
# displacement in mm, nominal / hand_hulls / object_16hulls / kp_x0.5 / kp_x2 / step_2ms /
# impratio_1: key 139: 2.2 / 2.7 / 2.5 / 1.9 / 2.5 / 1.8 / 4.3 (robust); key 240: 1.8 / 3.0 /
# 1.3 / 3.4 / 7.3 / 1.8 / 9.7 (robust); key 149: 9.0 / 9.8 / 11.0 / 33.8 / 13.3 / 28.2 / 31.5
# (fails three variants); key 235: 18.0 / 11.7 / 17.8 / 8.7 / 10.3 / 7.4 / 30.7 (fails impratio_1).
ROBUST_KEYS = [139, 240, 149, 235]


def _model_diff(a: mujoco.MjModel, b: mujoco.MjModel) -> set:
    """Names of the MjModel arrays / sizes and mjOption fields in which two models differ."""
    out = set()
    for obj, pre in ((a, ""), (a.opt, "opt.")):
        other = b if pre == "" else b.opt
        for k in dir(obj):
            if k.startswith("_"):
                continue
            try:
                x, y = getattr(obj, k), getattr(other, k)
            except Exception:
                continue
            if isinstance(x, np.ndarray):
                if x.shape != y.shape or not np.array_equal(x, y):
                    out.add(pre + k)
            elif isinstance(x, (int, float)) and not isinstance(x, bool) and x != y:
                out.add(pre + k)
    return out


def test_the_variant_set_is_fixed_and_named():
    names = [v.name for v in sim.ROBUST_VARIANTS]
    assert names == ["hand_hulls", "object_16hulls", "kp_x0.5", "kp_x2", "step_2ms", "impratio_1"]
    kinds = {v.name: v.kind for v in sim.ROBUST_VARIANTS}
    assert kinds == {"hand_hulls": "shape", "object_16hulls": "shape", "kp_x0.5": "data",
                     "kp_x2": "data", "step_2ms": "data", "impratio_1": "data"}
    for v in sim.ROBUST_VARIANTS:
        # one change each; data variants change only fields the MJX rollout reads as data
        assert len(v.config_fields()) + (v.hand_collision != "primitives") + (v.decomposition is not None) == 1
        if v.kind == "data":
            assert set(v.config_fields()) <= set(mjx_batch.DATA_FIELDS)
        cfg = v.sim_config(sim.SimConfig())
        cfg.validate()
    nominal = sim.SimConfig()
    assert variants.by_name("kp_x2")[0].sim_config(nominal).joint_kp == 2 * nominal.joint_kp
    assert variants.by_name("kp_x0.5,step_2ms")[1].sim_config(nominal).timestep == 0.002
    with pytest.raises(KeyError, match="unknown variants"):
        variants.by_name("no_such_variant")
    assert sim.SimConfig() == nominal      # the nominal setting itself is untouched


def test_each_variant_changes_exactly_what_it_says():
    nominal = sim.make_scene(HAND, OBJ_SHAPES)
    m0 = nominal.mj_model
    hand_act = [a for a in range(m0.nu) if m0.joint(int(m0.actuator_trnid[a, 0])).name not in
                hands.WRIST_JOINTS]
    wrist_act = [a for a in range(m0.nu) if a not in hand_act]
    hand_geoms = np.flatnonzero(m0.geom_contype == hands.HAND_CONTYPE)
    obj_geoms = np.flatnonzero(m0.geom_bodyid == nominal.obj_body)
    physics = {"actuator_gainprm", "actuator_biasprm", "dof_damping", "actuator_forcerange",
               "dof_armature", "body_mass", "body_inertia", "geom_friction", "opt.timestep",
               "opt.impratio"}
    for v in sim.ROBUST_VARIANTS:
        sc = sim.variant_scene(HAND, OBJ_SHAPES, v)
        m = sc.mj_model
        diff = _model_diff(m0, m)
        if v.name in ("kp_x0.5", "kp_x2"):
            k = dict(v.scale)["joint_kp"]
            assert diff == {"actuator_gainprm", "actuator_biasprm", "dof_damping"}, (v.name, diff)
            np.testing.assert_allclose(m.actuator_gainprm[hand_act, 0], k * m0.actuator_gainprm[hand_act, 0])
            np.testing.assert_array_equal(m.actuator_gainprm[wrist_act], m0.actuator_gainprm[wrist_act])
            np.testing.assert_array_equal(m.actuator_forcerange, m0.actuator_forcerange)
        elif v.name == "step_2ms":
            assert diff == {"opt.timestep"} and m.opt.timestep == 0.002
            assert sc.cfg.close_steps == 500 and sc.cfg.total_steps == 3500
        elif v.name == "impratio_1":
            assert diff == {"opt.impratio"} and m.opt.impratio == 1.0
        elif v.name == "hand_hulls":
            assert not diff & physics, diff & physics
            assert m.ngeom == m0.ngeom
            assert np.all(m.geom_type[hand_geoms] == mujoco.mjtGeom.mjGEOM_MESH)
            assert np.all(m0.geom_type[hand_geoms] != mujoco.mjtGeom.mjGEOM_MESH)
            assert np.all(m.mesh_vertnum[m.geom_dataid[hand_geoms]] <= hand_hulls.MAX_VERTICES)
            np.testing.assert_array_equal(m.geom_contype, m0.geom_contype)
            np.testing.assert_array_equal(m.geom_conaffinity, m0.geom_conaffinity)
            np.testing.assert_array_equal(m.geom_type[obj_geoms], m0.geom_type[obj_geoms])
            assert sc.n_hulls == nominal.n_hulls
        elif v.name == "object_16hulls":
            assert not diff & (physics - {"geom_friction"})   # mass properties: the nominal solid
            coll = (m.geom_contype | m.geom_conaffinity) > 0
            np.testing.assert_array_equal(m.geom_friction[coll, 0], sc.cfg.friction)   # more geoms, same values
            assert nominal.n_hulls == 8 and 8 < sc.n_hulls <= 16
            assert m.ngeom == m0.ngeom + sc.n_hulls - nominal.n_hulls
            np.testing.assert_array_equal(m.geom_type[hand_geoms], m0.geom_type[hand_geoms])
            assert sc.pad.n_hulls == 16 and sc.pad.n_vert == 32
        else:
            raise AssertionError(f"untested variant {v.name}")


def test_link_hulls_sit_on_the_link_meshes():
    """Every hull vertex is a vertex of its link's mesh (hull of the mesh, not of the primitive),
    placed in the body frame: checked against the visual meshes of a visual scene."""
    sc = sim.make_scene(HAND, OBJ_SHAPES, visual=True, hand_collision="hulls")
    m = sc.mj_model
    d = mujoco.MjData(m)
    d.qpos[sc.hand.nq + 3] = 1.0
    mujoco.mj_kinematics(m, d)

    def world(g):
        a, n = m.mesh_vertadr[m.geom_dataid[g]], m.mesh_vertnum[m.geom_dataid[g]]
        return d.geom_xpos[g] + m.mesh_vert[a:a + n] @ d.geom_xmat[g].reshape(3, 3).T

    checked = 0
    for g in np.flatnonzero(m.geom_contype == hands.HAND_CONTYPE):
        vis = [k for k in range(m.ngeom) if m.geom_bodyid[k] == m.geom_bodyid[g]
               and m.geom_group[k] == hands.VISUAL_GROUP and m.geom_type[k] == mujoco.mjtGeom.mjGEOM_MESH]
        if not vis:
            continue
        v, h = np.concatenate([world(k) for k in vis]), world(g)
        assert np.sqrt(((h[:, None] - v[None]) ** 2).sum(-1)).min(1).max() < 1e-6
        checked += 1
    assert checked >= 5


@pytest.fixture(scope="module")
def robust_c():
    q = round_q(HAND, ROBUST_OBJ, ROBUST_KEYS)
    far = q[:1].copy()
    far[:, 0] += 0.5                   # hand 0.5 m away: fails nominally
    qb = np.concatenate([q, far])
    return qb, sim.evaluate_robust(HAND, ROBUST_OBJ, qb, backend="c", nthread=2)


def test_robust_is_nominal_and_every_variant(robust_c):
    q, r = robust_c
    V, B = len(sim.ROBUST_VARIANTS), len(q)
    assert r.variants == tuple(v.name for v in sim.ROBUST_VARIANTS)
    assert r.success.shape == (V, B) and r.robust.shape == (B,) and len(r.seconds) == V + 1
    np.testing.assert_array_equal(r.robust, r.nominal.success & r.success.all(0))
    for k, res in enumerate(r.results):
        np.testing.assert_array_equal(res.success, r.success[k])
        np.testing.assert_array_equal(res.directions, r.nominal.directions)   # one closing rule
    assert r.nominal.success[:-1].all()            # committed grasps: nominal successes
    np.testing.assert_array_equal(r.robust, [True, True, False, False, False])
    assert r.success[:, 2].sum() == 3 and r.success[:, 3].sum() == 5   # keys 149, 235
    # the nominal result is sim.evaluate's
    np.testing.assert_array_equal(r.nominal.success,
                                  sim.evaluate(HAND, ROBUST_OBJ, q, backend="c", nthread=2).success)
    s = r.summary()
    assert s["robust"] == int(r.robust.sum()) and set(s["per_variant"]) == set(r.variants)


def test_a_nominal_failure_is_never_robust(robust_c, monkeypatch):
    q, r = robust_c
    assert not r.nominal.success[-1] and not r.robust[-1]
    # pruned: the variants run only on nominal successes, same robust labels
    p = sim.evaluate_robust(HAND, ROBUST_OBJ, q, backend="c", nthread=2,
                            variants=variants.by_name("impratio_1"), prune=True)
    assert not p.evaluated[0, -1] and p.evaluated[0, :-1].all()
    assert not p.success[0, -1] and not p.robust[-1]
    np.testing.assert_array_equal(p.success[0, :-1], r.success[r.variants.index("impratio_1"), :-1])
    # cascade: a grasp leaves once a variant fails it; the labels stay those of the full judge
    names = [v for v in ("impratio_1", "kp_x2") if v in r.variants]
    c = sim.evaluate_robust(HAND, ROBUST_OBJ, q, backend="c", nthread=2,
                            variants=variants.by_name(",".join(names)), prune="cascade")
    full = r.nominal.success & r.success[[r.variants.index(v) for v in names]].all(0)
    np.testing.assert_array_equal(c.robust, full)
    first = r.nominal.success & r.success[r.variants.index(names[0])]
    np.testing.assert_array_equal(c.evaluated[1], first)
    with pytest.raises(ValueError, match="prune must be"):
        sim.evaluate_robust(HAND, ROBUST_OBJ, q, backend="c", variants=(), prune="all")
    # labels already judged: the nominal rollouts are skipped (one evaluate call per variant, none
    # for the nominal scene), the robust labels are the same
    calls = []
    real = robust_mod.evaluate
    monkeypatch.setattr(robust_mod, "evaluate", lambda sc, *a, **kw: calls.append(sc.cfg) or real(sc, *a, **kw))
    k = sim.evaluate_robust(HAND, ROBUST_OBJ, q, backend="c", nthread=2,
                            variants=variants.by_name(",".join(names)), prune="cascade",
                            nominal_success=r.nominal.success)
    assert len(calls) == len(names)
    monkeypatch.undo()
    assert k.nominal is None and k.summary()["nominal"] == int(r.nominal.success.sum())
    np.testing.assert_array_equal(k.robust, full)
    np.testing.assert_array_equal(k.evaluated, c.evaluated)
    # given labels decide: a grasp called a failure is never run, nor robust
    told = r.nominal.success.copy()
    told[0] = False
    k0 = sim.evaluate_robust(HAND, ROBUST_OBJ, q, backend="c", nthread=2,
                             variants=variants.by_name(names[0]), prune=True, nominal_success=told)
    assert not k0.evaluated[0, 0] and not k0.robust[0]
    np.testing.assert_array_equal(k0.robust[1:], first[1:])
    # every label a failure: no rollout at all, nothing robust
    none = sim.evaluate_robust(HAND, ROBUST_OBJ, q, backend="c", variants=variants.by_name(names[0]),
                               prune="cascade", nominal_success=np.zeros(len(q), bool))
    assert not none.robust.any() and not none.evaluated.any() and none.results[0].backend == "c"
    # with nothing to run, an unknown backend is still the judge's one error, not a silent label
    with pytest.raises(ValueError, match="valid: 'auto', 'mjx', 'c'"):
        sim.evaluate_robust(HAND, ROBUST_OBJ, q, backend="cuda", variants=variants.by_name(names[0]),
                            prune="cascade", nominal_success=np.zeros(len(q), bool))
    # the unrun variant's result has a run one's dtypes and shapes (npz files mix the two)
    for f in ("success", "displacement", "contact_count", "penetration", "diverged", "directions"):
        a, b = getattr(none.results[0], f), getattr(k0.results[0], f)
        assert (a.dtype, a.shape) == (b.dtype, b.shape), f
    for bad, msg in ((r.nominal.success[:-1], "expected bool"), (r.nominal.success.astype(int), "expected bool")):
        with pytest.raises(ValueError, match=msg):
            sim.evaluate_robust(HAND, ROBUST_OBJ, q, backend="c", prune=True, nominal_success=bad)
    with pytest.raises(ValueError, match="needs prune"):
        sim.evaluate_robust(HAND, ROBUST_OBJ, q, backend="c", nominal_success=r.nominal.success)
    # a failing variant vetoes: robust under the empty set of variants is the nominal success
    e = sim.evaluate_robust(HAND, ROBUST_OBJ, q, backend="c", nthread=2, variants=())
    np.testing.assert_array_equal(e.robust, e.nominal.success)


def test_mjx_data_variants_share_the_nominal_compilation():
    """A data variant's MJX model has the nominal scene's tree structure (static fields), leaf
    shapes and compile config: the jit cache key of the rollout, so no compilation of its own.
    The variant's values are in the model's arrays."""
    import jax
    nominal = sim.make_scene(HAND, OBJ_SHAPES)
    mx0 = nominal.mjx_model
    leaves0, tree0 = jax.tree_util.tree_flatten(mx0)
    for v in sim.ROBUST_VARIANTS:
        if v.kind != "data":
            continue
        sc = sim.variant_scene(HAND, OBJ_SHAPES, v)
        leaves, tree = jax.tree_util.tree_flatten(sc.mjx_model)
        assert tree == tree0, v.name
        assert [(x.shape, x.dtype) for x in leaves] == [(x.shape, x.dtype) for x in leaves0], v.name
        assert mjx_batch.compile_config(sc.cfg) == mjx_batch.compile_config(nominal.cfg), v.name
        if v.name == "step_2ms":
            assert float(sc.mjx_model.opt.timestep) == pytest.approx(0.002)
        if v.name == "impratio_1":
            assert float(sc.mjx_model.opt.impratio) == 1.0
        if v.name.startswith("kp_"):
            np.testing.assert_allclose(np.asarray(sc.mjx_model.actuator_gainprm),
                                       sc.mj_model.actuator_gainprm, rtol=1e-6)


def test_mjx_data_variant_agrees_with_c():
    """impratio_1 on MJX gives C's labels on test_sim's batch (barrett on cube_medium: a hold, the
    hand far away, the palm buried), with at most the one compilation test_sim.py's MJX tests
    make for this batch shape (0 when they ran first in the session)."""
    from test_sim import FIXTURE, OBJ, _buried, _far
    with np.load(FIXTURE) as z:
        q_hold = z["q"].astype(np.float32)
    q = np.concatenate([q_hold, _far(q_hold), _buried(q_hold)])
    v = variants.by_name("impratio_1")[0]
    sc = sim.variant_scene(HAND, OBJ, v)
    n0 = sim.mjx_compile_count()
    m = sim.evaluate(sc, None, q, backend="mjx")
    assert sim.mjx_compile_count() - n0 <= 1
    c = sim.evaluate(sc, None, q, backend="c", nthread=2)
    np.testing.assert_array_equal(m.success, c.success)
    np.testing.assert_array_equal(c.success, [True, False, False])
    assert not m.diverged.any() and m.displacement[0] < 0.02


@pytest.mark.skipif(not os.environ.get("MANGO_SLOW_TESTS"),
                    reason="MJX compilations of the shape variants take minutes on CPU; "
                           "set MANGO_SLOW_TESTS=1 (experiments/robust_mjx_check.py runs them too)")
def test_mjx_every_variant_agrees_with_c_on_committed_grasps():
    """Labels MJX vs C per variant on robust committed grasps (clear margins on C)."""
    q = round_q(HAND, ROBUST_OBJ, ROBUST_KEYS[:2])
    rm = sim.evaluate_robust(HAND, ROBUST_OBJ, q, backend="mjx")
    rc = sim.evaluate_robust(HAND, ROBUST_OBJ, q, backend="c", nthread=2)
    np.testing.assert_array_equal(rm.success, rc.success)
    np.testing.assert_array_equal(rm.robust, rc.robust)


def test_shape_variants_get_their_own_padded_shape():
    fine = sim.variant_scene(HAND, OBJ_SHAPES, variants.by_name("object_16hulls")[0])
    assert fine.pad == mjx_batch.HullPad.for_decomposition(variants.FINE_DECOMPOSITION)
    assert fine.decomposition == variants.FINE_DECOMPOSITION
    hulls = objects.convex_decomposition(objects.load_object(OBJ_SHAPES), variants.FINE_DECOMPOSITION)
    assert len(hulls) == fine.n_hulls and max(len(h.vertices) for h in hulls) <= 32
    hh = sim.variant_scene(HAND, OBJ_SHAPES, variants.by_name("hand_hulls")[0])
    assert hh.hand_collision == "hulls" and hh.pad == mjx_batch.DEFAULT_PAD
    with pytest.raises(ValueError, match="hand_collision"):
        sim.make_scene(HAND, OBJ_SHAPES, hand_collision="spheres")
    # a config change outside the data fields is not a data variant
    assert mjx_batch.compile_config(dataclasses.replace(sim.SimConfig(), iterations=10)) != \
        mjx_batch.compile_config(sim.SimConfig())


def test_c_collider_switch_changes_only_the_ccd_flag():
    sc = sim.make_scene(HAND, OBJ_SHAPES)
    nominal = sim.make_scene(HAND, OBJ_SHAPES).mj_model
    sim.set_c_collider(sc.mj_model, "mpr")
    assert _model_diff(nominal, sc.mj_model) == {"opt.disableflags"}
    assert sc.mj_model.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_NATIVECCD)
    sim.set_c_collider(sc.mj_model, "native")
    assert _model_diff(nominal, sc.mj_model) == set()
    with pytest.raises(ValueError, match="collider 'gjk'"):
        sim.set_c_collider(sc.mj_model, "gjk")
