"""MJX vs MuJoCo C agreement on success, on grasps of mixed quality across the four hands.

    python experiments/sim_agreement.py --n 128 --out experiments/results/sim_agreement.json

Grasps come from mango_jax.sim.grasps (squeezed, perturbed, weak), or with ``--synth OBJECT``
from the synthesiser's judged training candidates of that object (the grasps the judge is used on:
``experiments/results/graspdata_candidates``, first n in file order). Writes per-hand counts,
agreement and success rates of both paths as JSON (atomically; hands already done are skipped).

    python experiments/sim_agreement.py --synth contactdb+alarm_clock --hands barrett,allegro \
        --out experiments/results/sim_agreement_synth.json
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import time
from pathlib import Path

import numpy as np

from mango_jax import sim
from mango_jax.sim import grasps as sim_grasps

COMMITTED_CANDIDATES = Path(__file__).resolve().parent / "results" / "graspdata_candidates"
PAIRS = [("barrett", "contactdb+cube_medium", 3), ("allegro", "ycb+mustard_bottle", 3),
         ("shadowhand", "contactdb+cube_medium", 2), ("sharpawave", "ycb+mustard_bottle", 2)]


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--n", type=int, default=128)
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("--chunk", type=int, default=8, help="MJX grasps per compiled call")
    p.add_argument("--iterations", type=int, default=None, help="override SimConfig.iterations")
    p.add_argument("--ls-iterations", type=int, default=None)
    p.add_argument("--hands", default=None, help="comma-separated subset of the hands")
    p.add_argument("--synth", default=None, help="use judged training candidates of this object")
    p.add_argument("--default-matmul-precision", action="store_true",
                   help="MJX's products at JAX's default precision (TF32 on a recent GPU) instead "
                        "of mjx_batch.MATMUL_PRECISION, to measure what that setting changes")
    p.add_argument("--override", default="{}", help="JSON SimConfig fields for judging (the grasps are "
                   "made under the defaults), e.g. '{\"impratio\": 10}'")
    p.add_argument("--out", default="experiments/results/sim_agreement.json")
    a = p.parse_args()
    if a.default_matmul_precision:      # before anything is traced
        from mango_jax.sim import mjx_batch
        mjx_batch.MATMUL_PRECISION = None
    import faulthandler
    faulthandler.dump_traceback_later(300, repeat=True)   # a stack every 5 min shows progress
    out = Path(a.out)
    res = json.loads(out.read_text()) if out.is_file() else {}
    for hand, obj, min_bodies in PAIRS:
        if hand in res or (a.hands and hand not in a.hands.split(",")):
            continue
        if a.synth:
            from mango_jax import dataset
            obj = a.synth
            f = dataset.candidate_path(COMMITTED_CANDIDATES, hand, obj, 0)
            if not f.is_file():
                print(f"{hand}: no candidates {f}; skipped", flush=True)
                continue
            q = np.load(f)["q"][:a.n].astype(np.float64)
            tag = np.zeros(len(q), np.int64)     # one kind: synthesised
        else:
            q, tag = sim_grasps.mixed_grasps(hand, obj, a.n, a.seed, min_bodies=min_bodies)
        print(hand, "grasps", np.bincount(tag, minlength=4).tolist(), flush=True)
        # Small MJX chunks on CPU: at batch 128 XLA:CPU stalled here (all threads idle, see sim.md).
        over = {k: v for k, v in dict(iterations=a.iterations, ls_iterations=a.ls_iterations).items()
                if v is not None} | json.loads(a.override)
        scene = sim.make_scene(hand, obj, dataclasses.replace(sim.SimConfig(), chunk=a.chunk, **over))
        t = time.perf_counter()
        rc = sim.evaluate(scene, None, q, backend="c")
        tc = time.perf_counter() - t
        t = time.perf_counter()
        rm = sim.evaluate(scene, None, q, backend="mjx")
        tm = time.perf_counter() - t
        agree = rc.success == rm.success
        res[hand] = dict(object=obj, n=len(q), agree=int(agree.sum()),
                         success_c=int(rc.success.sum()), success_mjx=int(rm.success.sum()),
                         diverged_c=int(rc.diverged.sum()), diverged_mjx=int(rm.diverged.sum()),
                         by_tag={int(k): dict(n=int((tag == k).sum()),
                                              success_c=int(rc.success[tag == k].sum()),
                                              agree=int(agree[tag == k].sum())) for k in range(4)},
                         disagree_disp_mm=[[round(1e3 * float(rc.displacement[i]), 1),
                                            round(1e3 * float(rm.displacement[i]), 1)]
                                           for i in np.flatnonzero(~agree)],
                         seconds_c=round(tc, 1), seconds_mjx_incl_compile=round(tm, 1))
        print(hand, json.dumps(res[hand]), flush=True)
        tmp = out.with_suffix(".tmp")
        tmp.write_text(json.dumps(res, indent=1))
        os.replace(tmp, out)
    tot = sum(r["n"] for r in res.values())
    ag = sum(r["agree"] for r in res.values())
    print(f"total {tot} grasps, agreement {ag / tot:.3f}")


if __name__ == "__main__":
    main()
