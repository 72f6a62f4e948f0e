"""Before/after: the committed data (converted hands, contact priors, grasp set, Gaussians, convex
decompositions, encoder releases) load and give the numbers recorded before the stage-subpackage
layout (issue 16) on fixed inputs. Reached only through ``mango_jax.<name>`` attributes, which
point to the modules' new homes, so this file did not change across the move.

The reference values (``fixtures/reference_numbers.json``) were written by :func:`measure` from
the code at 0a31399; regenerate them only for a deliberate change of the data or the numerics (the
encoder entries were, for the v2 encoder releases; nothing else moved).
"""
from __future__ import annotations

import importlib.resources
import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mango_jax as mj

REFERENCE = Path(__file__).parent / "fixtures" / "reference_numbers.json"
HANDS = ("shadowhand", "allegro", "barrett", "sharpawave")
OBJ = "ycb+banana"
RTOL, ATOL = 1e-5, 1e-6


def _data(name: str) -> Path:
    return Path(str(importlib.resources.files("mango_jax").joinpath("data", name)))


def _fixed_q(hm) -> jnp.ndarray:
    """A fixed, hand-agnostic q [Q]: wrist off the origin, joints at 30% of their range (mimic
    followers set from their leaders by the FK's own rule: not here, q is used as given)."""
    lo, hi = np.asarray(hm.q_lower), np.asarray(hm.q_upper)
    q = np.concatenate([[0.01, -0.02, 0.03, 0.1, -0.2, 0.3], lo[6:] + 0.3 * (hi[6:] - lo[6:])])
    return jnp.asarray(q, jnp.float32)


def _stats(a) -> list[float]:
    a = np.asarray(a, np.float64)
    return [float(a.sum()), float(np.abs(a).sum()), float(a.ravel()[0]), float(a.ravel()[-1])]


def measure() -> dict:
    """Every reference number, from the installed library and its committed data."""
    out: dict = {"splits": {s: len(mj.assets.split_objects(s))
                            for s in ("cmap.train", "cmap.test", "ycb_novel.test")}}
    prims = mj.load_primitives(OBJ)
    out["gaussians"] = {k: _stats(getattr(prims, k)) for k in ("mu", "rot", "sigma", "normal")}
    for kind in ("meshfit", "pointcloud"):
        out[f"gaussians_{kind}"] = _stats(mj.load_primitives(OBJ, kind).mu)
    hulls = mj.objects.convex_decomposition(mj.objects.load_object(OBJ))
    out["convex"] = [len(hulls)] + _stats(np.concatenate([h.vertices for h in hulls]))
    out["sim_signature"] = mj.graspdata.sim_signature()
    encoders = {r: mj.pretrain.load_release(_data(r)) for r in
                ("robot_encoder.msgpack", "robot_encoder_nokin.msgpack")}
    for name in HANDS:
        hand = mj.load_hand(name)
        hm = mj.hand_model(name)
        p = mj.keypoints(hm, _fixed_q(hm))
        rec = dict(joint_names=list(hand.joint_names), keypoints=_stats(p),
                   palm_point=_stats(hm.palm_point), approach=_stats(hm.approach),
                   weights=_stats(hm.weights), q_open=_stats(hm.q_open),
                   link_dist=int(np.asarray(hm.link_dist).sum()),
                   field=_stats(mj.field(p, prims)),
                   initial_q=_stats(mj.initial_q(jax.random.key(0), hm, prims)),
                   candidates=_stats(mj.synth.hand_geometry(hand).candidates))
        for r, (cfg, params) in encoders.items():
            phi = mj.pretrain.make_encode_fn(cfg)(params["encoder"], p)
            rec[r] = _stats(phi) + [float(jnp.std(phi))]
        try:
            g = mj.graspdata.load_grasps(name)
        except FileNotFoundError:          # the unseen hand has no training grasps
            g = None
        if g is not None:
            rec["grasps"] = [len(g["q"])] + _stats(g["q"]) + [float(np.nansum(g["penetration"]))]
        out[name] = rec
    return out


@pytest.fixture(scope="module")
def measured():
    return measure()


@pytest.fixture(scope="module")
def reference():
    return json.loads(REFERENCE.read_text())


# Where a record's signed sum sits (the abs sum follows it): [sum, |sum|, first, last, ...] from
# _stats, after a count in these two.
SUM_AT = {"convex": 1, "grasps": 1}
SUM_RTOL = 1e-6


def _close(got, want, where: str):
    if isinstance(want, dict):
        assert set(got) == set(want), where
        for k in want:
            _close(got[k], want[k], f"{where}.{k}")
    elif isinstance(want, (str, bool)) or (isinstance(want, list) and want and isinstance(want[0], str)):
        assert got == want, where
    else:
        got, want = np.asarray(got, np.float64), np.asarray(want, np.float64)
        atol = np.full(want.shape, ATOL)
        i = SUM_AT.get(where.rsplit(".", 1)[-1], 0)
        if want.ndim == 1 and len(want) >= i + 2:
            # A float32 sum of thousands of signed terms cancels (an encoder's: -74 of |.| 19,075):
            # its reordering error, which differs between CPUs (XLA vectorises for AVX2 and
            # AVX-512 differently), scales with the sum of magnitudes, not with the sum.
            atol[i] = max(ATOL, SUM_RTOL * abs(want[i + 1]))
        bad = np.abs(got - want) > atol + RTOL * np.abs(want)
        assert not bad.any(), f"{where}: got {got.tolist()}, recorded {want.tolist()}"


@pytest.mark.parametrize("part", ["splits", "gaussians", "gaussians_meshfit", "gaussians_pointcloud",
                                  "convex", "sim_signature", *HANDS])
def test_committed_data_gives_the_recorded_numbers(measured, reference, part):
    _close(measured[part], reference[part], part)
