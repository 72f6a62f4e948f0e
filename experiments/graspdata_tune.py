"""Pick the synthesiser's one setting on TRAINING objects (never test objects), on the GPU.

For each candidate setting, every seen hand synthesises N grasps on a few cmap.train objects,
the simulator judges them, and the script prints success rate, energies and GPU time per
setting (one JSON line each) and a summary, also written to experiments/results/graspdata_tune.json.

    python experiments/graspdata_tune.py --n 256 --objects 4
    python experiments/graspdata_tune.py --hands shadowhand --settings default distinct prim32

All objects of a setting and hand go through one accelerator call (vmapped over objects), so
each (setting, hand) costs one compilation plus one call.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import jax
import numpy as np

from mango_jax import assets, dataset, hands, sim
from mango_jax.optim import synth

SETTINGS = {
    "default": {},
    "long": dict(n_iter=4000, decay_every=40),
    "short": dict(n_iter=1000, decay_every=10),
    "cool": dict(temp_start=4.0),
    "far": dict(init_dist=(0.03, 0.08), init_close=(0.0, 0.3)),
    "distinct": dict(distinct_links=True),
    "prim32": dict(n_primitive_points=32),
    "distinct_prim32": dict(distinct_links=True, n_primitive_points=32),
    "distinct_prim32_wpen300": dict(distinct_links=True, n_primitive_points=32, w_pen=300.0),
    "distinct_cos0": dict(distinct_links=True, candidate_cos=0.0),
    "hulls": dict(object_surface="hulls"),
    "hulls_distinct": dict(object_surface="hulls", distinct_links=True),
    "hulls_prim32": dict(object_surface="hulls", n_primitive_points=32),
    "hulls_distinct_prim32": dict(object_surface="hulls", distinct_links=True, n_primitive_points=32),
    "dense": dict(n_object_points=4096, n_primitive_points=128),
    "hulls_dense": dict(object_surface="hulls", n_object_points=4096, n_primitive_points=128),
    "hulls_dense_distinct": dict(object_surface="hulls", n_object_points=4096, n_primitive_points=128,
                                 distinct_links=True),
}


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--n", type=int, default=256)
    p.add_argument("--objects", type=int, default=4)
    p.add_argument("--settings", nargs="*", default=list(SETTINGS))
    p.add_argument("--backend", default="auto")
    p.add_argument("--hands", nargs="*", default=None, help="default: the seen hands")
    p.add_argument("--object-names", nargs="*", default=None, help="cmap.train objects (default: --objects spread over the split)")
    p.add_argument("--override", default="{}", help="JSON SynthConfig fields applied to every setting")
    p.add_argument("--out", default=str(Path(__file__).parent / "results" / "graspdata_tune.json"))
    a = p.parse_args()
    print("devices:", jax.devices(), flush=True)
    train = assets.split_objects("cmap.train")
    objs = a.object_names or train[:: max(1, len(train) // a.objects)][:a.objects]
    if set(objs) - set(train):
        raise SystemExit(f"--object-names must be cmap.train objects; not: {sorted(set(objs) - set(train))}")
    out, geom_cache = {}, {}
    for name in a.settings:
        cfg = dataclasses.replace(synth.SynthConfig(), **{**SETTINGS[name], **json.loads(a.override)})
        row = {}
        for hn in a.hands or dataset.seen_hands():
            hand = hands.load_hand(hn)
            hg = synth.hand_geometry(hand, cfg)
            fn = synth.make_synth_fn(hand, cfg, over_objects=True)
            gkey = (cfg.grid_res, cfg.grid_margin, cfg.n_sdf_samples, cfg.n_object_points, cfg.object_surface)
            for o in objs:       # object arrays do not depend on the hand or the optimiser
                if (o, gkey) not in geom_cache:
                    geom_cache[o, gkey] = dataset.object_geometry(o, cfg)
            geoms = [geom_cache[o, gkey] for o in objs]
            keys = jax.numpy.stack([jax.random.split(jax.random.key(dataset.stable_seed("tune", o)), a.n)
                                    for o in objs])
            t0 = time.time()
            r = fn(hand.mjx_model, hg, synth.stack_objects([g for _, g in geoms]), keys)
            qs = np.asarray(jax.block_until_ready(r.q))
            t_syn = time.time() - t0      # includes compilation (one call per setting and hand)
            ok, tot, t_sim, dis, pen = 0, 0, 0.0, [], []
            for i, (obj, _) in enumerate(geoms):
                t0 = time.time()
                s = sim.evaluate(hand, obj, qs[i], backend=a.backend)
                t_sim += time.time() - t0
                ok += int(s.success.sum())
                tot += len(qs[i])
                dis.append(float(np.median(np.asarray(r.terms["max_contact_dist"][i]))))
                pen.append(float(np.median(1e3 * s.penetration)))
            row[hn] = dict(success=ok / tot, synth_s=round(t_syn, 1), sim_s=round(t_sim, 1),
                           median_max_contact_dist_m=float(np.mean(dis)), median_pen_mm=float(np.mean(pen)))
            print(json.dumps(dict(setting=name, hand=hn, **row[hn])), flush=True)
        out[name] = row
    path = Path(a.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(dict(objects=objs, n=a.n, settings={k: SETTINGS[k] for k in a.settings},
                                    results=out), indent=1))
    for k, row in out.items():
        print(k, {h: round(100 * v["success"], 1) for h, v in row.items()})


if __name__ == "__main__":
    main()
