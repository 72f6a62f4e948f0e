"""The data stage (graspdata): the resumable synth -> judge -> keep pipeline, its guards, and the
committed set."""
import dataclasses
import json
from pathlib import Path

import jax
import numpy as np
import pytest

from mango_jax import assets, dataset, hands, sim
from mango_jax.optim import synth

TINY = synth.SynthConfig(n_iter=6, decay_every=1, grid_res=32, n_sdf_samples=4000, n_object_points=256)
COMMITTED_CANDIDATES = (Path(__file__).resolve().parent.parent / "experiments" / "results"
                        / "graspdata_candidates")
OBJS = ["contactdb+cube_small", "ycb+banana"]


def test_training_inputs_refuse_test_objects_and_unseen_hands():
    splits = assets.load_splits()
    with pytest.raises(ValueError, match="unseen"):
        dataset.make_data([splits["hands"]["unseen"][0]], OBJS[:1])
    with pytest.raises(ValueError, match="test split"):
        dataset.make_data(["barrett"], [assets.split_objects("cmap.test")[0]])
    with pytest.raises(ValueError, match="phase"):
        dataset.make_data(["barrett"], OBJS[:1], phase="both")


def test_near_duplicates_are_dropped_and_distinct_grasps_kept():
    cfg = dataset.DataConfig()
    q = np.zeros((4, 10))
    q[1, :3] = 0.002                      # 2 mm away: duplicate of 0
    q[2, 6] = 0.5                         # one joint 0.5 rad away: distinct
    q[3, 3] = 0.5                         # wrist rotated 0.5 rad: distinct
    np.testing.assert_array_equal(dataset.near_duplicate_keep(q, cfg), [0, 2, 3])


def test_pipeline_synth_then_judge_resumes_and_keeps_only_successes(tmp_path):
    cfg = dataset.DataConfig(n_candidates=3, max_rounds=1, objects_per_call=2, synth=TINY)
    out, cand = tmp_path / "out", tmp_path / "cand"
    dataset.make_data(["barrett"], OBJS, cfg, out, backend="c", cand=cand, phase="synth", nthread=1)
    files = [dataset.candidate_path(cand, "barrett", o, 0) for o in OBJS]
    assert all(f.is_file() for f in files) and not out.exists()
    mtimes = [f.stat().st_mtime_ns for f in files]
    dataset.make_data(["barrett"], OBJS, cfg, out, backend="c", cand=cand, phase="synth", nthread=1)
    assert [f.stat().st_mtime_ns for f in files] == mtimes      # resumed: nothing redone
    dataset.make_data(["barrett"], OBJS, cfg, out, backend="c", cand=cand, phase="judge", nthread=1)
    hand = hands.load_hand("barrett")
    for o, f in zip(OBJS, files):
        z = np.load(f)
        assert z["q"].shape == (3, hand.nq) and z["simulated"].all()
        p = np.load(dataset.pair_path(out, "barrett", o))
        st = json.loads(str(p["stats"]))
        assert st["n_candidates"] == 3 and st["n_success"] == int(z["success"].sum())
        assert list(p["joint_names"]) == list(hand.joint_names)
        assert p["success"].all() and len(p["q"]) == st["n_kept"] <= st["n_success"]
        # the stored grasps are exactly the successful candidates
        ok = z["q"][z["success"]]
        for q in p["q"]:
            assert np.any(np.all(np.isclose(ok, q), axis=1))
    # Round 0 judged (here or on another host): one later synth run makes every round the short
    # pairs' success rate asks for (here all that are left: 3 candidates cannot give 100).
    more = dataclasses.replace(cfg, max_rounds=4, min_per_pair=100)
    dataset.make_data(["barrett"], OBJS, more, out, backend="c", cand=cand, phase="synth", nthread=1)
    assert all(dataset.candidate_path(cand, "barrett", o, r).is_file() for o in OBJS for r in (1, 2, 3))
    assert not any(dataset.candidate_path(cand, "barrett", o, 4).is_file() for o in OBJS)
    dataset.make_data(["barrett"], OBJS, more, out, backend="c", cand=cand, phase="judge", nthread=1)
    for o in OBJS:
        st = json.loads(str(np.load(dataset.pair_path(out, "barrett", o))["stats"]))
        assert st["rounds"] == 4 and st["n_candidates"] == 12
        seeds = {int(np.load(dataset.candidate_path(cand, "barrett", o, r))["seed"][0]) for r in range(4)}
        assert len(seeds) == 4                  # every round its own seed


def test_rounds_ahead_follows_the_success_rate():
    cfg = dataset.DataConfig(n_candidates=256, min_per_pair=100, max_rounds=16)
    assert dataset.rounds_ahead(0, 0, cfg) == 1       # nothing judged: no rate to go by
    assert dataset.rounds_ahead(7, 1, cfg) == 14      # 93 more at 7 per round
    assert dataset.rounds_ahead(60, 1, cfg) == 1
    assert dataset.rounds_ahead(90, 2, cfg) == 1
    assert dataset.rounds_ahead(0, 1, cfg) == 15      # nothing held yet: all rounds left
    assert dataset.rounds_ahead(20, 16, cfg) == 0
    robust = dataclasses.replace(cfg, keep="robust", min_robust=80)   # counts robust grasps
    assert dataset.target(robust) == 80 and dataset.rounds_ahead(20, 2, robust) == 6  # 60 at 10/round


def test_batched_over_objects_matches_one_object_calls():
    hand = hands.load_hand("barrett")
    hg = synth.hand_geometry(hand, TINY)
    ogs = [dataset.object_geometry(o, TINY)[1] for o in OBJS]
    keys = jax.numpy.stack([jax.random.split(jax.random.key(i), 2) for i in range(2)])
    many = synth.make_synth_fn(hand, TINY, over_objects=True)(hand.mjx_model, hg, synth.stack_objects(ogs), keys)
    one = synth.make_synth_fn(hand, TINY)
    for i, og in enumerate(ogs):
        r = one(hand.mjx_model, hg, og, keys[i])
        np.testing.assert_allclose(np.asarray(many.q[i]), np.asarray(r.q), atol=1e-4)
        np.testing.assert_allclose(np.asarray(many.energy[i]), np.asarray(r.energy), rtol=1e-3, atol=1e-6)


def _committed_pairs():
    return sorted(dataset.GRASPS_DIR.glob("*/*.npz")) if dataset.GRASPS_DIR.is_dir() else []


@pytest.mark.skipif(not _committed_pairs(), reason="no committed training grasps")
def test_committed_grasp_set_is_consistent_and_resimulates():
    train = set(assets.split_objects("cmap.train"))
    seen = set(dataset.seen_hands())
    checked = set()
    for f in _committed_pairs():
        z = np.load(f)
        hand_name, obj = str(z["hand"]), str(z["object"])
        assert hand_name in seen and obj in train and f.stem == obj
        hand = hands.load_hand(hand_name)
        assert list(z["joint_names"]) == list(hand.joint_names)
        assert z["q"].shape[1] == hand.nq and z["success"].all()
        hands.check_q(hand, z["q"])
        if hand_name not in checked:      # one pair per hand: its first grasps hold again
            checked.add(hand_name)
            r = sim.evaluate(hand, obj, z["q"][:4], backend="c", nthread=2)
            assert r.success.sum() >= 3, (f, r.summary())
        # The set's targets: >= 80 per pair, no near-duplicates left, metadata with every grasp.
        assert len(z["q"]) >= 80, f
        assert len(dataset.near_duplicate_keep(z["q"], dataset.DataConfig())) == len(z["q"]), f
        assert len(z["seed"]) == len(z["penetration"]) == len(z["q"])
    pairs = {(f.parent.name, f.stem) for f in _committed_pairs()}
    assert pairs == {(h, o) for h in seen for o in train}   # every seen hand x train object
    assert sum(len(np.load(f)["q"]) for f in _committed_pairs()) >= 14_000


@pytest.mark.parametrize("name", dataset.seen_hands())
def test_committed_contact_prior(name):
    from mango_jax.nets import robot_encoder
    hand = hands.load_hand(name)
    c = hands.contact_prior(hand)
    if c is None:
        pytest.skip(f"{name} has no contact prior yet")
    k = len(hand.keypoints.body)
    assert c.shape == (k,) and np.all((c >= 0) & (c <= 1)) and np.isclose(c.max(), 1.0)
    w = robot_encoder.contact_weights(c, k)
    assert np.isclose(w.mean(), 1.0, atol=1e-5) and w.min() > 0
    # Synthesised grasps touch with the finger links: their keypoints score above the root body's.
    body = np.asarray(hand.keypoints.body)
    root = body == body.min()       # MuJoCo numbers parents first: the root-most link with keypoints
    assert root.any() and c[~root].mean() > c[root].mean()


def test_judge_prefilter_skips_far_candidates(tmp_path):
    src = dataset.candidate_path(COMMITTED_CANDIDATES, "barrett", "contactdb+alarm_clock", 0)
    assert src.is_file(), f"committed candidates missing: {src}"
    z = np.load(src)
    keep = ("q", "e_max_contact_dist", "energy")
    f = tmp_path / "c.npz"
    np.savez(f, **{k: z[k][:8] for k in keep})
    thr = float(np.median(z["e_max_contact_dist"][:8]))
    out = dataset.judge_file(f, sim.make_scene("barrett", "contactdb+alarm_clock"), "c", thr, nthread=1)
    run = z["e_max_contact_dist"][:8] <= thr
    np.testing.assert_array_equal(out["simulated"], run)
    assert not out["success"][~run].any() and np.all(np.isinf(out["displacement"][~run]))
    # the simulated ones get the labels the full judgement gave them
    np.testing.assert_array_equal(out["success"][run], z["success"][:8][run])
    again = dataset.judge_file(f, None, "c")          # already judged: read back, not re-run
    np.testing.assert_array_equal(again["success"], out["success"])


def test_labels_of_another_simulation_setting_are_judged_again(tmp_path):
    obj = "contactdb+alarm_clock"
    z = np.load(dataset.candidate_path(COMMITTED_CANDIDATES, "barrett", obj, 0))
    held = np.flatnonzero(z["success"])[:2]          # committed candidates that hold now
    f = tmp_path / "c.npz"
    np.savez(f, **{k: z[k][held] for k in ("q", "e_max_contact_dist", "energy")})
    weak = dataclasses.replace(sim.SimConfig(), push_scale=50.0)     # pushes no grasp survives
    first = dataset.judge_file(f, sim.make_scene("barrett", obj, weak), "c", nthread=1)
    assert not first["success"].any()
    assert dataset.is_judged(first, dataset.sim_signature(weak)) and not dataset.is_judged(first)
    again = dataset.judge_file(f, sim.make_scene("barrett", obj), "c", nthread=1)
    assert dataset.is_judged(again) and again["success"].all()
