"""The committed field-model release and `make demo` on it (CPU): the release matches the committed
encoder, synthesis is deterministic per key and feasible, the demo writes its pictures and summary."""
from __future__ import annotations

import json

import jax
import numpy as np
import pytest

from mango_jax import api, assets, demo, hands
from mango_jax.hands import handmodel
from mango_jax.optim import RealiseConfig
from mango_jax.train import field as T

OBJECT = assets.split_objects("cmap.test")[0]


@pytest.fixture(scope="module")
def fm():
    return T.load_release()


def test_committed_release_matches_the_committed_encoder(fm):
    meta = json.loads(fm.meta_json)
    enc = T.encoder_path(fm.cfg)
    assert enc.is_file() and assets.file_sha256(enc) == meta["encoder_sha256"]
    assert meta["step"] > 0 and meta["epochs"] > 0
    assert fm.cfg.data.objects == "gaussians" and fm.cfg.fields == "mahalanobis"


def test_same_key_same_grasps_inside_the_feasible_set(fm):
    hm = handmodel.hand_model("barrett")
    prims = api.load_primitives(OBJECT, fm.cfg.data.objects)
    synth = jax.jit(api.synthesize, static_argnames=("n", "cfg"))
    cfg = RealiseConfig(steps=20, field=fm.cfg.fields)
    a, m_a = synth(fm, hm, prims, jax.random.key(3), n=3, cfg=cfg)
    b, _ = synth(fm, hm, prims, jax.random.key(3), n=3, cfg=cfg)
    c, _ = synth(fm, hm, prims, jax.random.key(4), n=3, cfg=cfg)
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert not np.allclose(np.asarray(a), np.asarray(c))
    assert np.isfinite(np.asarray(m_a)).all() and (np.asarray(m_a) >= 0).all()
    hands.check_q(hands.load_hand("barrett"), np.asarray(a))          # limits (and couplings)


def test_demo_synthesises_judges_and_draws(tmp_path):
    summary = demo.run_demo(tmp_path, OBJECT, ["barrett"], n=2, seed=0)
    row = summary["hands"]["barrett"]
    with np.load(tmp_path / "barrett" / "grasps.npz") as z:
        assert z["success"].dtype == bool and z["success"].shape == (2,)
        assert row["n_success"] == int(z["success"].sum())
        assert row["success_rate"] == pytest.approx(z["success"].mean())
    assert (tmp_path / "barrett" / "grasps.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "summary.json").read_text())["object"] == OBJECT
