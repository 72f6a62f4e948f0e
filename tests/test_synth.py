"""Grasp synthesiser: energies, gradients, and a tiny end-to-end run judged by the simulator."""
import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax.test_util import check_grads

from mango_jax import dataset, hands, objects
from mango_jax.hands import kinematics
from mango_jax.optim import synth

CFG = synth.SynthConfig(grid_res=48, n_sdf_samples=8000, n_object_points=256)


@functools.lru_cache(maxsize=None)
def _object(name):
    return dataset.object_geometry(name, CFG)


def test_sdf_signs_and_distance_on_cube():
    obj, og = _object("contactdb+cube_small")
    lo, hi = obj.mesh.bounds
    c = 0.5 * (lo + hi)
    half = 0.5 * (hi - lo)
    pts = jnp.asarray([c, c + [half[0] + 0.02, 0, 0], c - [0, 0, half[2] + 0.05], c + [half[0] - 0.005, 0, 0]],
                      jnp.float32)
    d = np.asarray(synth.sdf(og, pts))
    assert d[0] < -0.5 * half.min()                      # centre: deep inside
    np.testing.assert_allclose(d[1], 0.02, atol=2e-3)     # 2 cm off a face
    np.testing.assert_allclose(d[2], 0.05, atol=3e-3)     # outside the grid margin
    np.testing.assert_allclose(d[3], -0.005, atol=2e-3)   # 5 mm inside a face
    n = np.asarray(synth.sdf_normal(og, pts[1:2]))[0]
    assert n[0] > 0.95


def test_force_closure_antipodal_lower_than_one_sided():
    obj, og = _object("contactdb+cube_small")
    lo, hi = obj.mesh.bounds
    c = 0.5 * (lo + hi)
    half = 0.5 * (hi - lo)
    ex, ey = np.array([half[0], 0, 0]), np.array([0, 0.3 * half[1], 0])
    def e_fc(x):
        x = jnp.asarray(x, jnp.float32)
        return float(synth.force_closure(x - og.centre, -synth.sdf_normal(og, x)))
    antipodal = e_fc([c + ex, c - ex, c + ex + ey, c - ex + ey])
    one_sided = e_fc([c + ex, c + ex + ey, c + ex - ey, c + ex + 0.5 * ey])
    assert antipodal < 0.05 and one_sided > 10.0         # |sum n|^2 = 16 for four equal normals
    assert antipodal < 0.01 * one_sided


def test_primitive_sdf_values():
    p = jnp.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [0.0, 0.0, 0.5]])
    size = jnp.array([0.1, 0.2, 0.3])
    np.testing.assert_allclose(synth._primitive_sdf(synth._SPHERE, size, p), [-0.1, 0.2, 0.4], atol=1e-6)
    np.testing.assert_allclose(synth._primitive_sdf(synth._CAPSULE, size, p), [-0.1, 0.2, 0.2], atol=1e-6)
    np.testing.assert_allclose(synth._primitive_sdf(synth._BOX, size, p), [-0.1, 0.2, 0.2], atol=1e-6)


def test_energy_gradients_match_finite_differences():
    hand = hands.load_hand("barrett")
    _, og = _object("contactdb+cube_small")
    hg = synth.hand_geometry(hand, CFG)
    q0 = synth.init_grasp(jax.random.key(3), hg, og, CFG)
    # Move the grasp in so that every term is active (contacts near, some penetration).
    toward = og.centre - q0[:3]
    q0 = q0.at[:3].add(0.03 * toward / jnp.linalg.norm(toward))
    c = jnp.arange(CFG.n_contacts)
    prev = jax.config.jax_enable_x64
    jax.config.update("jax_enable_x64", True)
    try:
        f64 = lambda t: jax.tree_util.tree_map(
            lambda a: a.astype(jnp.float64) if hasattr(a, "dtype") and jnp.issubdtype(a.dtype, jnp.floating) else a, t)
        model, hg64, og64 = f64(hand.mjx_model), f64(hg), f64(og)
        kp = f64(kinematics.Keypoints(local=jnp.asarray(hand.keypoints.local),
                                      normal=jnp.asarray(hand.keypoints.normal),
                                      body=jnp.asarray(hand.keypoints.body)))
        @jax.jit
        def energy(q):
            t = synth.energy_terms(model, kp, hg64, og64, q, c)
            return synth.total_energy(t, CFG)
        q = jnp.asarray(q0, jnp.float64)
        assert float(energy(q)) > 0
        # The SDF grid is trilinear (C0 at cell faces, voxel ~1 mm) and hundreds of points enter
        # the penetration sums, so a finite difference crosses cell faces: measured deviations
        # are ~1-2% (eps 1e-6..1e-4); a wrong term or factor would be far off. Smooth parts are
        # checked tightly below.
        check_grads(energy, (q,), order=1, modes=["rev"], eps=1e-5, atol=1e-3, rtol=3e-2)
        p = jax.random.normal(jax.random.key(2), (16, 3), jnp.float64) * 0.2
        size = jnp.array([0.1, 0.2, 0.3], jnp.float64)
        for gt in (synth._SPHERE, synth._CAPSULE, synth._BOX):
            check_grads(lambda x: synth._primitive_sdf(gt, size, x), (p,), order=1, eps=1e-6,
                        atol=1e-5, rtol=1e-5)
        check_grads(lambda x, n: synth.force_closure(x, n),
                    (jax.random.normal(jax.random.key(0), (4, 3), jnp.float64),
                     jax.random.normal(jax.random.key(1), (4, 3), jnp.float64)), order=2)
    finally:
        jax.config.update("jax_enable_x64", prev)


def test_hand_geometry_is_derived_for_every_hand():
    for name in hands.list_hands():
        hand = hands.load_hand(name)
        hg = synth.hand_geometry(hand, CFG)
        assert len(hg.candidates) >= CFG.n_contacts
        np.testing.assert_allclose(np.linalg.norm(hg.approach), 1.0, atol=1e-5)
        assert np.all(np.asarray(hg.spen_thr) >= 0) and np.asarray(hg.spen_thr).max() <= CFG.spen_margin


def test_tiny_run_gives_a_simulated_success():
    pytest.importorskip("mujoco")
    from mango_jax import sim
    hand = hands.load_hand("barrett")
    obj, og = _object("contactdb+cylinder_small")
    cfg = dataclasses_replace(CFG, n_iter=800, decay_every=8)
    res = synth.synthesize(hand, og, jax.random.key(0), 16, cfg)
    q = np.asarray(res.q)
    hands.check_q(hand, q)
    assert np.all(np.isfinite(np.asarray(res.energy)))
    s = sim.evaluate(hand, obj, q, backend="c")
    assert s.success.sum() >= 1, (s.summary(), np.asarray(res.terms["dis"]))


def dataclasses_replace(cfg, **kw):
    import dataclasses
    return dataclasses.replace(cfg, **kw)


def test_primitive_points_lie_on_the_collision_primitives():
    hand = hands.load_hand("shadowhand")
    cfg = dataclasses_replace(CFG, n_primitive_points=16)
    hg = synth.hand_geometry(hand, cfg)
    assert hg.prim_points.shape == (len(hg.geom_type), 16, 3)
    # In each primitive's own frame the points are on its surface (signed distance ~ 0).
    local = jnp.einsum("gji,gsj->gsi", hg.geom_mat, hg.prim_points - hg.geom_pos[:, None])
    d = jax.vmap(synth._primitive_sdf)(hg.geom_type, hg.geom_size, local)
    assert float(jnp.abs(d).max()) < 5e-4    # tessellation of curved primitives (0.13 mm measured)
    assert synth.hand_geometry(hand, CFG).prim_points.shape[1] == 0


def test_typed_primitive_distances_match_the_per_geom_path():
    # The energy evaluates one distance function per geom type; it must equal the traced select.
    hand = hands.load_hand("shadowhand")      # capsules, cylinders and boxes
    hg = synth.hand_geometry(hand, CFG)
    assert {t for t, _ in hg.type_groups} == set(np.asarray(hg.geom_type).tolist())
    p = jax.random.uniform(jax.random.key(3), (len(hg.geom_type), 64, 3), minval=-0.03, maxval=0.03)
    ref = jax.vmap(synth._primitive_sdf)(hg.geom_type, hg.geom_size, p)
    for t, i in hg.type_groups:
        i = np.asarray(i)
        d = synth._typed_sdf(t, hg.geom_size[i][:, None], p[i])
        np.testing.assert_allclose(np.asarray(d), np.asarray(ref[i]), atol=1e-6)
    assert float((ref < 0).mean()) > 0.01     # some points fall inside, so both signs are tested


def test_distinct_link_contacts_are_sampled_and_kept():
    hand = hands.load_hand("shadowhand")      # 17 of its candidates share the palm link
    hg = synth.hand_geometry(hand, CFG)
    keys = jax.random.split(jax.random.key(0), 256)
    draw = lambda distinct: jax.vmap(lambda k: synth.sample_contacts(k, hg, 4, distinct))(keys)
    ok = lambda c: np.asarray(jax.vmap(lambda ci: synth.on_distinct_links(hg, ci))(c))
    assert ok(draw(True)).all()
    assert ok(draw(False)).mean() < 0.8       # uniform draws often share a link (0.5 measured)
    # Through the optimiser, contact switches keep the links distinct.
    obj, og = _object("contactdb+cube_small")
    cfg = dataclasses_replace(CFG, n_iter=40, decay_every=1, distinct_links=True)
    res = synth.synthesize(hand, og, jax.random.key(1), 8, cfg)
    body = np.asarray(hand.keypoints.body)[np.asarray(res.contacts)]
    assert all(len(set(b)) == 4 for b in body), body


def test_hull_surface_points_lie_on_the_outer_surface_of_the_hulls():
    obj = objects.load_object("contactdb+alarm_clock")     # 8 overlapping hulls
    hulls = objects.convex_decomposition(obj)
    pts = synth.hull_surface_points(hulls, 2000, seed=0)
    assert pts.shape == (2000, 3)
    # Signed distance to each hull: max over its face planes (<= 0 inside).
    sd = np.stack([np.max(pts @ n.T - off[None], 1) for n, off in synth.hull_planes(hulls)], 1)
    assert np.all(np.abs(sd).min(1) < 1e-6)              # on some hull's surface
    assert np.all(sd.min(1) > -1e-6)                     # inside none
    cfg = dataclasses_replace(CFG, object_surface="hulls")
    _, og = dataset.object_geometry("contactdb+alarm_clock", cfg)
    d = np.asarray(synth.sdf(og, jnp.asarray(pts[:200], jnp.float32)))
    assert np.median(np.abs(d)) < 1.5e-3                 # grid resolution (48^3 here)
    with pytest.raises(ValueError, match="object_surface"):
        dataset.object_geometry("contactdb+alarm_clock", dataclasses_replace(CFG, object_surface="x"))
