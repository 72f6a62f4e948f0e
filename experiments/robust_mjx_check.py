"""MJX against C under every robust-success variant, on a few committed grasps of one pair:
labels per variant, compilations added per variant (data variants: none beyond the nominal
scene's; shape variants: one each), wall times. On this 2-core CPU a few minutes per hand.

    python experiments/robust_mjx_check.py --hand barrett --object contactdb+alarm_clock --index 2,7,13 \
        --out experiments/results/robust_mjx_check.json
"""
from __future__ import annotations

import argparse
import datetime
import json
import sys
import time
from pathlib import Path

import numpy as np

from mango_jax import dataset, sim
from mango_jax.assets.fileio import atomic_write
from mango_jax.eval.records import git_commit
from mango_jax.sim import variants as variants_lib

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--hand", default="barrett")
    p.add_argument("--object", default="contactdb+alarm_clock")
    p.add_argument("--n", type=int, default=8, help="the first N committed grasps of the pair")
    p.add_argument("--index", default="", help="comma-separated grasp indices instead of --n")
    p.add_argument("--variants", default=",".join(v.name for v in sim.ROBUST_VARIANTS))
    p.add_argument("--out", type=Path, default=None)
    a = p.parse_args(argv)
    with np.load(dataset.GRASPS_DIR / a.hand / f"{a.object}.npz") as z:
        idx = [int(i) for i in a.index.split(",")] if a.index else list(range(a.n))
        q = z["q"][idx].astype(np.float32)
    rows = []
    hand_obj = dict(hand=a.hand, object=a.object, index=idx)
    for v in [None] + list(variants_lib.by_name(a.variants)):
        sc = sim.make_scene(a.hand, a.object) if v is None else sim.variant_scene(a.hand, a.object, v)
        t = time.perf_counter()
        c = sim.evaluate(sc, None, q, backend="c", nthread=2)
        tc = time.perf_counter() - t
        n0 = sim.mjx_compile_count()
        t = time.perf_counter()
        m = sim.evaluate(sc, None, q, backend="mjx")
        tm = time.perf_counter() - t
        row = dict(variant="nominal" if v is None else v.name, kind="nominal" if v is None else v.kind,
                   n=len(q), c_success=int(c.success.sum()), mjx_success=int(m.success.sum()),
                   agree=int((c.success == m.success).sum()),
                   compilations_added=sim.mjx_compile_count() - n0,
                   c_s=round(tc, 1), mjx_s=round(tm, 1),
                   c_disp_mm=np.round(1e3 * np.minimum(c.displacement, 9.999), 1).tolist(),
                   mjx_disp_mm=np.round(1e3 * np.minimum(m.displacement, 9.999), 1).tolist(),
                   mjx_diverged=int(m.diverged.sum()), c_diverged=int(c.diverged.sum()))
        rows.append(row)
        print(json.dumps(row), flush=True)
    if a.out:
        rec = dict(date=datetime.date.today().isoformat(), commit=git_commit(ROOT),
                   device="2-core CPU (MJX on CPU, float32; C 2 threads)",
                   command="python experiments/robust_mjx_check.py " + " ".join(argv or sys.argv[1:]),
                   **hand_obj, rows=rows)
        atomic_write(a.out, json.dumps(rec, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
