"""Field-model training speed: steps/s of the jitted step on a fixed batch (default config), the
parameter count, and peak device memory where the backend reports it. Writes a record.

    python experiments/bench_field.py --steps 5 --record experiments/results/records/field_train_cpu.json

``--parts`` also times the two halves of a training step apart (batch sampling: q0, MJX FK and the
frozen encoder; the jitted train step on a fixed batch), to show which one bounds the speed.
"""
from __future__ import annotations

import argparse
import time

import jax
import jax.numpy as jnp

from mango_jax.eval import records
from mango_jax.train import field as T


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=5)
    ap.add_argument("--record", default=None)
    ap.add_argument("--parts", action="store_true", help="also time batch sampling and the step apart")
    ap.add_argument("--device-name", default=None, help="card name for the record (default: JAX's)")
    a = ap.parse_args()
    cfg = T.FieldTrainConfig()
    data = T.load_data(cfg)
    steps = T.total_steps(cfg, data.n_train)
    state = T.init_state(jax.random.key(0), cfg, data, steps)
    mcfg = T.model_config(cfg)
    rows = T.train_rows(data, 0, jax.random.key(1), cfg.batch_size)
    t = time.perf_counter()
    batch = jax.block_until_ready(T.batch_for(data, 0, rows, jax.random.key(2), cfg))
    t_batch_compile = time.perf_counter() - t
    t = time.perf_counter()
    state, m = T.train_step(state, batch, jax.random.key(0), cfg=mcfg, steps=steps)
    jax.block_until_ready(m["loss"])
    t_compile = time.perf_counter() - t
    t = time.perf_counter()
    for s in range(a.steps):
        batch = T.batch_for(data, 0, rows, jax.random.key(3 + s), cfg)
        state, m = T.train_step(state, batch, jax.random.key(s), cfg=mcfg, steps=steps)
    jax.block_until_ready(m["loss"])
    sps = a.steps / (time.perf_counter() - t)
    parts = {}
    if a.parts:
        t = time.perf_counter()
        for s in range(a.steps):
            b = T.batch_for(data, 0, rows, jax.random.key(3 + s), cfg)
        jax.block_until_ready(b)
        parts["batch_per_s"] = a.steps / (time.perf_counter() - t)
        t = time.perf_counter()
        for s in range(a.steps):
            state, m = T.train_step(state, batch, jax.random.key(s), cfg=mcfg, steps=steps)
        jax.block_until_ready(m["loss"])
        parts["step_only_per_s"] = a.steps / (time.perf_counter() - t)
    n_par = sum(x.size for x in jax.tree_util.tree_leaves(state.params))
    stats = getattr(jax.local_devices()[0], "memory_stats", lambda: None)() or {}
    peak = stats.get("peak_bytes_in_use", 0) / 2**30
    dev = a.device_name or jax.local_devices()[0].device_kind
    epoch_s = data.n_train / cfg.batch_size / sps
    print(dict(steps_per_s=sps, epoch_s=epoch_s, params=n_par, compile_s=t_compile,
               batch_compile_s=t_batch_compile, peak_gib=peak, **parts), flush=True)
    if a.record:
        records.write_record(
            a.record, command=f"python experiments/bench_field.py --steps {a.steps}", device=dev,
            columns=["config", "params", "steps/s (batch 24, with batch sampling)", "epoch (s)",
                     "150 epochs (h)", "step compile (s)", "peak memory (GiB)"],
            rows=[["paper defaults (FieldNetConfig())", n_par, round(sps, 3), round(epoch_s, 1),
                   round(150 * epoch_s / 3600, 2), round(t_compile, 1), round(peak, 2) if peak else "n/a"]],
            config=dict(batch_size=cfg.batch_size, n_train=data.n_train))


if __name__ == "__main__":
    main()
