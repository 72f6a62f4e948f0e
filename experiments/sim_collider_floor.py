"""How much of the MJX-C disagreement is the collider alone: MuJoCo C with its native CCD vs C with the
older MPR collider (``mjDSBL_NATIVECCD``), on the agreement grasps (mango_jax.sim.grasps, seed 7),
per physics variant; plus C against itself with 1 mrad of joint noise. C only, so seconds per hand here.

    python experiments/sim_collider_floor.py --out experiments/results/sim_collider_floor.json

"marginal" counts native-CCD displacements within 8 mm of the 20 mm success threshold.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
from pathlib import Path

import numpy as np

from mango_jax import sim
from mango_jax.sim import grasps as sim_grasps

PAIRS = [("barrett", "contactdb+cube_medium", 3), ("allegro", "ycb+mustard_bottle", 3)]


def _set_geoms(field, value, col=None):
    """An in-place change of a per-geom model field (or its column col) on every geom."""
    def f(m):
        a = getattr(m, field)
        if col is None:
            a[:] = value
        else:
            a[:, col] = value
    return f


# name: (SimConfig overrides, optional in-place change of the compiled model)
VARIANTS = {
    "default": ({}, None),
    "solref 0.01": ({}, _set_geoms("geom_solref", 0.01, 0)),
    "solref 0.04": ({}, _set_geoms("geom_solref", 0.04, 0)),
    "margin 1 mm": ({}, _set_geoms("geom_margin", 0.001)),
    "10 iterations": ({"iterations": 10, "ls_iterations": 20}, None),
    "2.5 ms step": ({"timestep": 0.0025}, None),
    "impratio 1": ({"impratio": 1.0}, None),
    "kp 1.5": ({"joint_kp": 1.5}, None),
    "kp 6": ({"joint_kp": 6.0}, None),
    "torque cap 2.5": ({"joint_force_limit": 2.5}, None),
}


def _judge(hand, obj, q, over, fn, collider="native"):
    sc = sim.make_scene(hand, obj, dataclasses.replace(sim.SimConfig(), **over))
    if fn:
        fn(sc.mj_model)
    sim.set_c_collider(sc.mj_model, collider)
    return sc, sim.evaluate(sc, None, q, backend="c")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--n", type=int, default=128)
    p.add_argument("--variants", default=",".join(VARIANTS))
    p.add_argument("--out", default="")
    a = p.parse_args(argv)
    res = {}
    for hand, obj, min_bodies in PAIRS:
        q, _ = sim_grasps.mixed_grasps(hand, obj, a.n, 7, min_bodies=min_bodies)
        for name in a.variants.split(","):
            over, fn = VARIANTS[name]
            sc, nat = _judge(hand, obj, q, over, fn)
            _, mpr = _judge(hand, obj, q, over, fn, collider="mpr")
            row = dict(n=len(q), native=int(nat.success.sum()), mpr=int(mpr.success.sum()),
                       agree=int((nat.success == mpr.success).sum()),
                       marginal=int((np.abs(nat.displacement - sc.cfg.success_dist) < 0.008).sum()))
            if name == "default":
                rng = np.random.default_rng(0)
                flips = []
                for _ in range(3):
                    qq = q.copy()
                    qq[:, 6:] = np.clip(qq[:, 6:] + rng.normal(0, 1e-3, qq[:, 6:].shape),
                                        sc.hand.q_lower[6:], sc.hand.q_upper[6:])
                    flips.append(int((sim.evaluate(sc, None, qq, backend="c").success == nat.success).sum()))
                row["noise_1mrad_agree"] = flips
            res[f"{hand}/{name}"] = row
            print(hand, name, json.dumps(row), flush=True)
    if a.out:
        tmp = Path(a.out).with_suffix(".tmp")
        tmp.write_text(json.dumps(res, indent=1))
        os.replace(tmp, a.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
