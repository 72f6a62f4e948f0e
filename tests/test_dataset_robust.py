"""Training set v2: the robust judge's labels merged into a copy of the committed grasp set, and
the field model's data keeping exactly the robust grasps."""
from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from mango_jax.assets.fileio import BadFileError
from mango_jax.dataset import GRASPS_DIR, field_data as fd
from mango_jax.dataset.grasps import load_grasps
from mango_jax.dataset.robust import merge_robust
from mango_jax.hands import handmodel

RESULTS = Path(__file__).resolve().parent.parent / "experiments" / "results"
JUDGED, CANDIDATES = RESULTS / "robust_trainset_all", RESULTS / "graspdata_candidates"
HAND = "shadowhand"
OBJECTS = ("contactdb+alarm_clock", "contactdb+hammer")


@pytest.fixture()
def sets(tmp_path):
    """(grasps dir, judged dir): two shadowhand pairs copied from the committed files, the grasp
    files as they were before the merge (without robust labels)."""
    g, j = tmp_path / "grasps" / HAND, tmp_path / "judged" / HAND
    g.mkdir(parents=True), j.mkdir(parents=True)
    for o in OBJECTS:
        z = dict(np.load(GRASPS_DIR / HAND / f"{o}.npz"))
        np.savez(g / f"{o}.npz", **{k: v for k, v in z.items() if k not in ("robust", "robust_setting")})
        shutil.copy(JUDGED / HAND / f"{o}.npz", j)
    return tmp_path / "grasps", tmp_path / "judged"


def test_merge_writes_the_judges_labels_and_keeps_everything_else(sets):
    grasps, judged = sets
    before = {o: dict(np.load(grasps / HAND / f"{o}.npz")) for o in OBJECTS}
    summary = merge_robust(judged, grasps, [HAND])
    want = [np.load(judged / HAND / f"{o}.npz")["robust"] for o in OBJECTS]
    s = summary[HAND]
    assert (s["pairs"], s["n"], s["robust"]) == (2, sum(map(len, want)), int(sum(w.sum() for w in want)))
    assert set(s["pairs_below"]) == {o for o, w in zip(OBJECTS, want) if w.sum() < 80}
    for o, w in zip(OBJECTS, want):
        z = np.load(grasps / HAND / f"{o}.npz")
        np.testing.assert_array_equal(z["robust"], w)
        for k, v in before[o].items():
            np.testing.assert_array_equal(z[k], v)
    g = load_grasps(HAND, grasps)
    np.testing.assert_array_equal(g["robust"], np.concatenate(want))
    # the field data keeps exactly the robust rows, in order
    hm = handmodel.hand_model(HAND)
    nom = fd.load_hand_grasps(hm, list(OBJECTS), fd.FieldDataConfig(grasps="nominal"), grasps)
    rob = fd.load_hand_grasps(hm, list(OBJECTS), fd.FieldDataConfig(grasps="robust", max_penetration=0),
                              grasps)
    np.testing.assert_array_equal(rob.q, nom.q[np.concatenate(want)])
    assert len(rob.val) >= 2 and len(rob.train) + len(rob.val) == len(rob.q)
    # the penetration bound (v2's default) drops the robust grasps that start deeper than it
    pen = g["penetration"]
    bound = float(np.median(pen[g["robust"]]))
    cut = fd.load_hand_grasps(hm, list(OBJECTS), fd.FieldDataConfig(grasps="robust", max_penetration=bound),
                              grasps)
    np.testing.assert_array_equal(cut.q, nom.q[g["robust"] & (pen <= bound)])
    assert 0 < len(cut.q) < len(rob.q)
    with pytest.raises(ValueError, match="max_penetration must be >= 0"):
        fd.load_hand_grasps(hm, list(OBJECTS), fd.FieldDataConfig(grasps="robust", max_penetration=-1),
                            grasps)


def test_merge_refuses_a_missing_or_partial_pair_before_writing(sets):
    grasps, judged = sets
    (judged / HAND / f"{OBJECTS[1]}.npz").unlink()
    with pytest.raises(FileNotFoundError, match=re.escape(f"{HAND}/{OBJECTS[1]}") + ".*data robust-judge"):
        merge_robust(judged, grasps, [HAND])
    assert "robust" not in np.load(grasps / HAND / f"{OBJECTS[0]}.npz").files   # nothing written
    z = dict(np.load(JUDGED / HAND / f"{OBJECTS[1]}.npz"))
    z["index"] = z["index"][:10]
    np.savez(judged / HAND / f"{OBJECTS[1]}.npz", **z)
    with pytest.raises(BadFileError, match="covers 10 of the pair's"):
        merge_robust(judged, grasps, [HAND])


def test_robust_data_without_labels_names_the_fix(sets):
    grasps, _ = sets
    hm = handmodel.hand_model(HAND)
    with pytest.raises(ValueError, match="no robust labels.*data robust"):
        fd.load_hand_grasps(hm, list(OBJECTS), fd.FieldDataConfig(grasps="robust"), grasps)
    with pytest.raises(ValueError, match="unknown data.grasps"):
        fd.load_hand_grasps(hm, list(OBJECTS), fd.FieldDataConfig(grasps="all"), grasps)


def test_the_committed_labels_are_current_for_the_judges_default(sets):
    """The committed judge files carry labels the data stage's default setting accepts (so `make
    robust` resumes them instead of judging 19,982 grasps again)."""
    from mango_jax.dataset import robust
    from mango_jax.sim import variants
    sig = robust.judge_setting(variants.by_name(robust.JUDGE_ORDER), 0, cascade=True)
    for o in OBJECTS:
        assert robust.same_labels(str(np.load(JUDGED / HAND / f"{o}.npz")["setting"]), sig)
    other = robust.judge_setting(variants.by_name(robust.JUDGE_ORDER[:-1]), 0, cascade=True)
    assert not robust.same_labels(str(np.load(JUDGED / HAND / f"{OBJECTS[0]}.npz")["setting"]), other)


def test_judge_writes_a_pair_file_and_resumes(tmp_path):
    """One barrett pair, its first 2 grasps, two data variants: the file holds the labels of
    sim.evaluate_robust; a rerun, or one with the variants reordered, skips it; another subset
    re-judges it."""
    from mango_jax import sim
    from mango_jax.dataset import robust
    hand, obj, names = "barrett", "contactdb+cell_phone", ("impratio_1", "kp_x2")
    judged = tmp_path / "judged"
    done = robust.judge_robust(GRASPS_DIR, judged, [hand], [obj], names, per_pair=2, progress=False)
    assert [(d["hand"], d["object"]) for d in done] == [(hand, obj)]
    z = np.load(judged / hand / f"{obj}.npz")
    assert list(z["index"]) == [0, 1] and list(z["variants"]) == list(names)
    q = np.load(GRASPS_DIR / hand / f"{obj}.npz")["q"][:2].astype(np.float32)
    from mango_jax.sim import variants
    r = sim.evaluate_robust(hand, obj, q, backend="c", variants=variants.by_name(names),
                            prune="cascade")
    np.testing.assert_array_equal(z["robust"], r.robust)
    np.testing.assert_array_equal(z["nominal_success"], r.nominal.success)
    assert robust.judge_robust(GRASPS_DIR, judged, [hand], [obj], names, per_pair=2,
                               progress=False) == []
    assert robust.judge_robust(GRASPS_DIR, judged, [hand], [obj], names[::-1], per_pair=2,
                               cascade=False, progress=False) == []
    again = robust.judge_robust(GRASPS_DIR, judged, [hand], [obj], names, per_pair=1, progress=False)
    assert len(again) == 1 and list(np.load(judged / hand / f"{obj}.npz")["index"]) == [0]
    agg = robust.aggregate_robust(judged, [hand], variants.by_name(names),
                                  robust.judge_setting(variants.by_name(names), 1, True))
    assert (agg[hand]["pairs"], agg[hand]["n"]) == (1, 1)


def test_configs_saved_before_v2_read_as_trained_on_every_grasp(tmp_path):
    """A release or workdir config without data.grasps (v1 and earlier) was trained on the nominal
    set: it loads as such, and a run started then does not resume on the robust set."""
    import dataclasses
    import json
    from mango_jax import config as config_lib
    from mango_jax.train import field
    from mango_jax.train.runs import check_resumable
    rel = field.load_release().cfg.data                              # the committed v2 release
    assert (rel.grasps, rel.max_penetration) == ("robust", 0.01)
    cfg = field.FieldTrainConfig()
    d = config_lib.config_to_dict(cfg)
    del d["data"]["grasps"]
    assert field.saved_config(d).data.grasps == "nominal"
    (tmp_path / "config.json").write_text(json.dumps(d))
    robust = dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, grasps="robust"))
    with pytest.raises(ValueError, match="differs in \\['data'\\]"):
        check_resumable(tmp_path, robust, field._RESUMABLE, legacy=field._legacy)
    check_resumable(tmp_path, dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, grasps="nominal")),
                    field._RESUMABLE, legacy=field._legacy)


def test_robust_rounds_label_count_and_keep_robust_grasps_first(tmp_path):
    """DataConfig.keep='robust' on one allegro pair (one judged round of 256, 157 successes) as it
    was kept under the nominal rule (150 lowest-energy successes, their committed robust labels):
    the round's labels come from the pair file where it has them and the 7 others are judged now
    (the same labels as the committed round labels); the pair is re-kept with its counted grasps
    first, exactly as committed; a judge file of other grasps is refused, and the judge reuses the
    rows it still has."""
    import json
    from mango_jax import hands
    from mango_jax.dataset.grasps import DataConfig, finalize_pair, make_data
    from mango_jax.dataset.robust import judge_robust, round_setting
    hand, obj = "allegro", "contactdb+hammer"
    cand, out, judged = tmp_path / "cand", tmp_path / "grasps", tmp_path / "judged"
    for d in (cand, out, judged):
        (d / hand).mkdir(parents=True)
    shutil.copy(CANDIDATES / hand / f"{obj}.r0.npz", cand / hand)
    committed_labels = np.load(RESULTS / "graspdata_candidates_robust" / hand / f"{obj}.r0.npz")["robust"]
    finalize_pair(hands.load_hand(hand), obj, DataConfig(), cand, out)        # the nominal rule
    nominal = dict(np.load(out / hand / f"{obj}.npz"))
    np.savez(out / hand / f"{obj}.npz", **nominal, robust=committed_labels[nominal["key_index"]],
             robust_setting=np.asarray(round_setting()))
    cfg = DataConfig(keep="robust", max_rounds=1)
    make_data([hand], [obj], cfg, out, backend="c", cand=cand, phase="judge", nthread=2)
    z = np.load(cand / hand / f"{obj}.r0.npz")
    lab = np.load(tmp_path / "cand_robust" / hand / f"{obj}.r0.npz")
    ok, src = z["success"], lab["source"]
    assert ok.sum() == 157 and len(nominal["q"]) == 150
    np.testing.assert_array_equal(src > 0, ok)                  # every success labelled, only they
    assert (src == 2).sum() == 7 and not lab["robust"][~ok].any()
    np.testing.assert_array_equal(lab["robust"], committed_labels)   # copied and judged alike
    # per variant, only for the grasps judged now: the cascade runs a grasp until its first failure
    from mango_jax.dataset.robust import JUDGE_ORDER
    ev, sv, judged_now = lab["evaluated"], lab["success"], src == 2
    assert list(lab["variants"]) == list(JUDGE_ORDER) and not ev[:, ~judged_now].any()
    assert ev[0, judged_now].all() and not (sv & ~ev).any()
    np.testing.assert_array_equal(lab["robust"][judged_now], sv[:, judged_now].all(0))
    for i in np.flatnonzero(judged_now):
        ran = int(ev[:, i].sum())
        assert ev[:ran, i].all() and (sv[:ran - 1, i].all() and (ran == len(ev) or not sv[ran - 1, i]))
    assert np.isfinite(lab["displacement"][ev]).all() and np.isnan(lab["displacement"][~ev]).all()
    new = np.load(out / hand / f"{obj}.npz")
    committed = np.load(GRASPS_DIR / hand / f"{obj}.npz")
    np.testing.assert_array_equal(new["q"], committed["q"])     # re-kept as the committed pair
    np.testing.assert_array_equal(new["robust"], committed["robust"])
    st = json.loads(str(new["stats"]))
    counted = lab["robust"] & ok & (z["penetration"] <= cfg.max_penetration)
    c_new = new["robust"] & (new["penetration"] <= cfg.max_penetration)
    k = int(c_new.sum())
    assert st["n_counted"] == counted.sum() and st["n_kept_counted"] == k
    assert c_new[:k].all() and not c_new[k:].any()              # counted grasps first
    mtime = (tmp_path / "cand_robust" / hand / f"{obj}.r0.npz").stat().st_mtime_ns
    make_data([hand], [obj], cfg, out, backend="c", cand=cand, phase="judge", nthread=2)
    assert (tmp_path / "cand_robust" / hand / f"{obj}.r0.npz").stat().st_mtime_ns == mtime  # reused
    # a judge file of other grasps (3 rows unknown, another digest) is refused; the judge reuses
    # the rows of the grasps it still has and judges the 3 others, as the committed file has them
    was = dict(np.load(JUDGED / hand / f"{obj}.npz"))
    poisoned = dict(was, q_digest=np.asarray("0" * 16), key_index=was["key_index"].copy())
    poisoned["key_index"][:3] = -1
    np.savez(judged / hand / f"{obj}.npz", **poisoned)
    with pytest.raises(BadFileError, match="other grasps"):
        merge_robust(judged, out, [hand])
    (done,) = judge_robust(out, judged, [hand], [obj], progress=False)
    assert (done["judged"], done["reused"]) == (3, 147)
    j = np.load(judged / hand / f"{obj}.npz")
    for key in ("robust", "nominal_success", "nominal_displacement", "success"):
        np.testing.assert_array_equal(j[key], was[key], err_msg=key)
    merge_robust(judged, out, [hand])
    np.testing.assert_array_equal(np.load(out / hand / f"{obj}.npz")["robust"], committed["robust"])
