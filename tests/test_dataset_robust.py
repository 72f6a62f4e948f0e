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

JUDGED = Path(__file__).resolve().parent.parent / "experiments" / "results" / "robust_trainset_all"
HAND = "shadowhand"
OBJECTS = ("contactdb+alarm_clock", "contactdb+hammer")


@pytest.fixture()
def sets(tmp_path):
    """(grasps dir, judged dir): two shadowhand pairs copied from the committed files."""
    g, j = tmp_path / "grasps" / HAND, tmp_path / "judged" / HAND
    g.mkdir(parents=True), j.mkdir(parents=True)
    for o in OBJECTS:
        shutil.copy(GRASPS_DIR / HAND / f"{o}.npz", g)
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
    rob = fd.load_hand_grasps(hm, list(OBJECTS), fd.FieldDataConfig(grasps="robust"), grasps)
    np.testing.assert_array_equal(rob.q, nom.q[np.concatenate(want)])
    assert len(rob.val) >= 2 and len(rob.train) + len(rob.val) == len(rob.q)


def test_merge_refuses_a_missing_or_partial_pair_before_writing(sets):
    grasps, judged = sets
    (judged / HAND / f"{OBJECTS[1]}.npz").unlink()
    with pytest.raises(FileNotFoundError, match=re.escape(f"{HAND}/{OBJECTS[1]}") + ".*robust_judge.py --all"):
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
