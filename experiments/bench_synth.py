"""Grasp-synthesis cost: ms per candidate per annealing step, per hand and batch size.

    python experiments/bench_synth.py [--hands shadowhand,barrett] [--batches 64] [--iters 60]
        [--object contactdb+hammer] [--out results.json]
Each hand is timed twice: with the collision primitives grouped by type (the default, one distance
function per type present) and with ``type_groups=()`` (all four distance functions per primitive,
selected at run time), on the same keys. Prints one JSON line per (hand, batch, path).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import time

import jax
import numpy as np

from mango_jax import dataset, hands
from mango_jax.assets import fileio
from mango_jax.optim import synth


def bench(hand, og, hg, cfg, batch: int) -> tuple[float, np.ndarray]:
    fn = synth.make_synth_fn(hand, cfg)
    keys = jax.random.split(jax.random.key(0), batch)
    jax.block_until_ready(fn(hand.mjx_model, hg, og, keys))   # compile
    t = time.perf_counter()
    r = jax.block_until_ready(fn(hand.mjx_model, hg, og, keys))
    return 1e3 * (time.perf_counter() - t) / (cfg.n_iter * batch), np.asarray(r.energy)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--hands", default="shadowhand,allegro,barrett")
    p.add_argument("--object", default="contactdb+hammer")
    p.add_argument("--batches", default="64")
    p.add_argument("--iters", type=int, default=60)
    p.add_argument("--out", default=None)
    args = p.parse_args()
    cfg = dataclasses.replace(synth.SynthConfig(), n_iter=args.iters, decay_every=1)
    og = dataset.object_geometry(args.object, cfg)[1]
    dev = jax.devices()[0]
    rows = []
    for name in args.hands.split(","):
        hand = hands.load_hand(name)
        hg = synth.hand_geometry(hand, cfg)
        for b in map(int, args.batches.split(",")):
            ms = {}
            for path, h in (("typed", hg), ("select", hg.replace(type_groups=()))):
                ms[path], e = bench(hand, og, h, cfg, b)
                ms[path + "_energy"] = e
            r = dict(hand=name, object=args.object, batch=b, iters=args.iters,
                     geom_types={int(t): len(i) for t, i in hg.type_groups},
                     ms_typed=round(ms["typed"], 3), ms_select=round(ms["select"], 3),
                     same_energy=bool(np.allclose(ms["typed_energy"], ms["select_energy"], rtol=1e-5)),
                     device=f"{dev.platform}:{dev.device_kind}", host_cores=os.cpu_count(),
                     jax=jax.__version__)
            print(json.dumps(r), flush=True)
            rows.append(r)
    if args.out:
        fileio.atomic_write(args.out, json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
