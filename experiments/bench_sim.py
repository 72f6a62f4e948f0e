"""Throughput of the simulation test: MJX (batched, accelerator) vs MuJoCo C (threads).

Per hand, with one cmap object, grasps of mixed quality (mango_jax.sim.grasps), this
measures MJX env-steps/s and grasps/s at a few batch sizes (the second call, after
compilation; compile time reported separately) and MuJoCo C env-steps/s on N threads.
Prints one JSON line per measurement and a JSON table at the end (also written to --out).

    python experiments/bench_sim.py --hands shadowhand,allegro,barrett --batches 1024,4096 \
        --c-batch 256 --out bench_sim.json

A time budget (--budget seconds) skips the remaining MJX batch sizes once it is spent.
``--mixed K`` also times each MJX batch spread over K objects (the object and the first
cmap.test objects after it; ``sim.evaluate_many``: each grasp gathers its object's model), the
way Table I and the pool agreement batch their judging (throughput only: the same grasps on
every object).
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


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--hands", default="shadowhand,allegro,barrett,sharpawave")
    p.add_argument("--object", default="contactdb+cube_medium")
    p.add_argument("--batches", default="1024,4096")
    p.add_argument("--c-batch", type=int, default=256)
    p.add_argument("--c-threads", type=int, default=os.cpu_count())
    p.add_argument("--n-grasps", type=int, default=64, help="distinct grasps (tiled to the batch)")
    p.add_argument("--max-geom-pairs", type=int, default=None)
    p.add_argument("--max-contact-points", type=int, default=None)
    p.add_argument("--iterations", type=int, default=None)
    p.add_argument("--no-mjx", action="store_true")
    p.add_argument("--no-c", action="store_true")
    p.add_argument("--mjx-on-cpu", action="store_true",
                   help="run MJX even when JAX has no accelerator (minutes of compile, slow)")
    p.add_argument("--budget", type=float, default=330.0)
    p.add_argument("--mixed", type=int, default=0, help="also time MJX batches over K objects")
    p.add_argument("--out", default=None)
    a = p.parse_args()
    import jax
    t_start = time.perf_counter()
    cfg = sim.SimConfig()
    over = {k: v for k, v in dict(max_geom_pairs=a.max_geom_pairs,
                                   max_contact_points=a.max_contact_points,
                                   iterations=a.iterations).items() if v is not None}
    cfg = dataclasses.replace(cfg, **over)
    T = cfg.total_steps
    rows = []
    device = str(jax.devices()[0])
    if jax.default_backend() == "cpu" and not a.mjx_on_cpu and not a.no_mjx:
        print("no accelerator: MJX skipped (C only); pass --mjx-on-cpu to time MJX on this CPU", flush=True)
        a.no_mjx = True
    for hand in a.hands.split(","):
        q, _ = sim_grasps.mixed_grasps(hand, a.object, a.n_grasps, seed=0)
        if not a.no_c:
            scene = sim.make_scene(hand, a.object, cfg)
            qc = np.resize(q, (a.c_batch, q.shape[1]))
            t = time.perf_counter()
            r = sim.evaluate(scene, None, qc, backend="c", nthread=a.c_threads)
            dt = time.perf_counter() - t
            row = dict(hand=hand, backend="c", threads=a.c_threads, batch=a.c_batch,
                       seconds=round(dt, 2), env_steps_per_s=round(a.c_batch * T / dt),
                       grasps_per_s=round(a.c_batch / dt, 1),
                       success_rate=round(float(r.success.mean()), 3), cpu=os.cpu_count())
            rows.append(row)
            print(json.dumps(row), flush=True)
            _save(a, cfg, T, rows, t_start)
        if a.no_mjx:
            continue
        for b in (int(x) for x in a.batches.split(",")):
            if time.perf_counter() - t_start > a.budget:
                print(json.dumps(dict(hand=hand, batch=b, skipped="time budget spent")), flush=True)
                continue
            scene = sim.make_scene(hand, a.object, dataclasses.replace(cfg, chunk=b))
            qb = np.resize(q, (b, q.shape[1]))
            t = time.perf_counter()
            sim.evaluate(scene, None, qb, backend="mjx")
            t_first = time.perf_counter() - t
            t = time.perf_counter()
            r = sim.evaluate(scene, None, qb, backend="mjx")
            dt = time.perf_counter() - t
            row = dict(hand=hand, backend="mjx", device=device, batch=b, seconds=round(dt, 2),
                       compile_s=round(t_first - dt, 1), env_steps_per_s=round(b * T / dt),
                       grasps_per_s=round(b / dt, 1), success_rate=round(float(r.success.mean()), 3),
                       diverged=int(r.diverged.sum()), ngeom=scene.mj_model.ngeom,
                       hulls=scene.n_hulls)
            rows.append(row)
            print(json.dumps(row), flush=True)
            _save(a, cfg, T, rows, t_start)
            if a.mixed > 1:
                rows.append(_mixed(a, hand, cfg, b, qb, T, device))
                _save(a, cfg, T, rows, t_start)
    print(json.dumps(_save(a, cfg, T, rows, t_start), indent=1))


def _save(a, cfg, T: int, rows: list, t_start: float) -> dict:
    """The table so far, written atomically to a.out (after every row, so a call that a time
    limit ends keeps what it measured)."""
    table = dict(config=dict(timestep=cfg.timestep, steps_per_grasp=T, iterations=cfg.iterations,
                             ls_iterations=cfg.ls_iterations, solver=cfg.solver,
                             integrator=cfg.integrator, max_contact_points=cfg.max_contact_points,
                             max_geom_pairs=cfg.max_geom_pairs, object=a.object),
                 rows=rows, total_s=round(time.perf_counter() - t_start, 1))
    if a.out:
        tmp = Path(a.out).with_suffix(".tmp")
        tmp.write_text(json.dumps(table, indent=1))
        os.replace(tmp, a.out)
    return table


def _mixed(a, hand: str, cfg, b: int, qb: np.ndarray, T: int, device: str) -> dict:
    """One MJX batch of b grasps over a.mixed objects (evaluate_many), timed on its second call."""
    from mango_jax import assets
    objs = [a.object] + [o for o in assets.split_objects("cmap.test") if o != a.object][:a.mixed - 1]
    scenes = [sim.make_scene(hand, o, dataclasses.replace(cfg, chunk=b)) for o in objs]
    qs = np.array_split(qb, len(objs))
    t = time.perf_counter()
    sim.evaluate_many(scenes, qs, backend="mjx")
    t_first = time.perf_counter() - t
    t = time.perf_counter()
    rs = sim.evaluate_many(scenes, qs, backend="mjx")
    dt = time.perf_counter() - t
    row = dict(hand=hand, backend="mjx-mixed", device=device, batch=b, objects=len(objs),
               hulls=[sc.n_hulls for sc in scenes], seconds=round(dt, 2),
               compile_s=round(t_first - dt, 1), env_steps_per_s=round(b * T / dt),
               grasps_per_s=round(b / dt, 1),
               success_rate=round(float(np.mean(np.concatenate([r.success for r in rs]))), 3))
    print(json.dumps(row), flush=True)
    return row


if __name__ == "__main__":
    main()
