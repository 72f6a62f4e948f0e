"""Pick the synthesiser's one setting on TRAINING objects (never test objects), on the GPU.

For each candidate setting, every seen hand synthesises N grasps on a few cmap.train objects,
the simulator judges them, and the script prints success rate, energies and GPU time per
setting (one JSON line each) and a summary, also written to experiments/results/graspdata_tune.json.

    python experiments/graspdata_tune.py --n 256 --objects 4
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import jax
import numpy as np

from mango_jax import assets, graspdata, hands, sim, synth

SETTINGS = {
    "default": {},
    "long": dict(n_iter=4000, decay_every=40),
    "short": dict(n_iter=1000, decay_every=10),
    "cool": dict(temp_start=4.0),
    "far": dict(init_dist=(0.03, 0.08), init_close=(0.0, 0.3)),
}


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--n", type=int, default=256)
    p.add_argument("--objects", type=int, default=4)
    p.add_argument("--settings", nargs="*", default=list(SETTINGS))
    p.add_argument("--backend", default="auto")
    a = p.parse_args()
    print("devices:", jax.devices(), flush=True)
    train = assets.split_objects("cmap.train")
    objs = train[:: max(1, len(train) // a.objects)][:a.objects]
    out = {}
    for name in a.settings:
        cfg = dataclasses.replace(synth.SynthConfig(), **SETTINGS[name])
        row = {}
        for hn in graspdata.seen_hands():
            hand = hands.load_hand(hn)
            hg = synth.hand_geometry(hand, cfg)
            fn = synth.make_synth_fn(hand, cfg)
            ok, tot, t_syn, t_sim, dis, pen = 0, 0, 0.0, 0.0, [], []
            for o in objs:
                obj, og = graspdata.object_geometry(o, cfg)
                keys = jax.random.split(jax.random.key(graspdata.stable_seed("tune", o)), a.n)
                t0 = time.time()
                r = fn(hand.mjx_model, hg, og, keys)
                q = np.asarray(jax.block_until_ready(r.q))
                t_syn += time.time() - t0
                t0 = time.time()
                s = sim.evaluate(hand, obj, q, backend=a.backend)
                t_sim += time.time() - t0
                ok += int(s.success.sum())
                tot += len(q)
                dis.append(float(np.median(np.asarray(r.terms["max_contact_dist"]))))
                pen.append(float(np.median(1e3 * s.penetration)))
            row[hn] = dict(success=ok / tot, synth_s=round(t_syn, 1), sim_s=round(t_sim, 1),
                           median_max_contact_dist_m=float(np.mean(dis)), median_pen_mm=float(np.mean(pen)))
            print(json.dumps(dict(setting=name, hand=hn, **row[hn])), flush=True)
        out[name] = row
    path = Path(__file__).parent / "results" / "graspdata_tune.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(dict(objects=objs, n=a.n, settings={k: SETTINGS[k] for k in a.settings},
                                    results=out), indent=1))
    for k, row in out.items():
        print(k, {h: round(100 * v["success"], 1) for h, v in row.items()})


if __name__ == "__main__":
    main()
