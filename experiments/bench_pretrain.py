"""Benchmark the pretraining step (steps/s, compile time, memory) and the loss-term balance.

Runs the full (paper-default) config unless overridden, for both encoders (with and without
L_kin), on whatever device JAX picks. Prints one JSON line per variant and a summary with the
number of steps that fit in a 10-minute GPU command (minus start-up and compile).

    python -m experiments.bench_pretrain                          # full config, both variants
    python -m experiments.bench_pretrain --steps 30 --config.batch_size=8 --config.encoder.dim=64

Writes ``--out`` (JSON) if given. Uses no checkpoints and writes nothing else.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp

from mango_jax import hands
from mango_jax.nets import robot_encoder as R
from mango_jax.train import pretrain as P


def _grad_norms(params, batch, cfg):
    """Encoder-gradient norms of L_morph and of kin_weight * L_kin separately (loss balance)."""
    enc, dec = P.networks(cfg)

    def terms(pe):
        b = batch.p1.shape[0]
        phi = enc.apply(pe, jnp.concatenate([batch.p1, batch.p2]))
        l_morph = R.morph_loss(phi[:b], phi[b:], batch.p1, cfg.tau).mean()
        p2_hat = dec.apply(params["decoder"], phi[:b], batch.code2, batch.palm2)
        p1_hat = dec.apply(params["decoder"], phi[b:], batch.code1, batch.palm1)
        l_kin = R.kin_loss(p1_hat, batch.p1, p2_hat, batch.p2, batch.weights).mean()
        return l_morph, cfg.kin_weight * l_kin

    g_m = jax.grad(lambda pe: terms(pe)[0])(params["encoder"])
    g_k = jax.grad(lambda pe: terms(pe)[1])(params["encoder"])
    norm = lambda g: jnp.sqrt(sum(jnp.sum(x * x) for x in jax.tree_util.tree_leaves(g)))
    return norm(g_m), norm(g_k)


def bench(cfg: P.PretrainConfig, steps: int) -> dict:
    names = P.training_hands(cfg)
    t0 = time.perf_counter()
    samplers = [P.make_sampler(hands.load_hand(n), cfg) for n in names]
    state = P.init_state(jax.random.key(cfg.seed), cfg, 256)
    step = P.make_train_step(cfg)
    key = jax.random.key(1)
    # Compile: every hand's sampler and the (shared) train step.
    for i, s in enumerate(samplers):
        state, m = step(state, s(jax.random.fold_in(key, i)))
    jax.block_until_ready(m)
    compile_s = time.perf_counter() - t0

    # Sampling alone, then the full loop (sampling + step), as the trainer runs it.
    t = time.perf_counter()
    for i in range(steps):
        b = samplers[i % len(samplers)](jax.random.fold_in(key, 10_000 + i))
    jax.block_until_ready(b)
    sample_s = (time.perf_counter() - t) / steps
    t = time.perf_counter()
    for i in range(steps):
        state, m = step(state, samplers[i % len(samplers)](jax.random.fold_in(key, 20_000 + i)))
    jax.block_until_ready(m)
    step_s = (time.perf_counter() - t) / steps

    g_m, g_k = jax.jit(_grad_norms, static_argnames="cfg")(state.params, b, cfg=P.model_config(cfg))
    dev = jax.devices()[0]
    mem = dev.memory_stats() if hasattr(dev, "memory_stats") else None
    return dict(
        variant="no_kin" if cfg.no_kin else "kin", device=str(dev.device_kind),
        batch_size=cfg.batch_size, steps_timed=steps, compile_s=round(compile_s, 2),
        ms_per_step=round(1e3 * step_s, 3), steps_per_s=round(1.0 / step_s, 2),
        ms_per_sample_batch=round(1e3 * sample_s, 3),
        steps_in_540s=int((540 - compile_s) / step_s),
        grad_norm_encoder_morph=float(g_m), grad_norm_encoder_kin=float(g_k),
        peak_mem_gib=(round(mem["peak_bytes_in_use"] / 2**30, 2) if mem and "peak_bytes_in_use"
                      in mem else None),
        metrics={k: float(v) for k, v in m.items()})


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=200, help="timed steps per variant")
    p.add_argument("--variants", default="kin,no_kin")
    p.add_argument("--out", default=None)
    args, rest = p.parse_known_args(argv)
    overrides = [r[len("--config."):] for r in rest if r.startswith("--config.")]
    if len(overrides) != len(rest):
        p.error(f"unrecognised arguments {rest}")
    base = P.apply_overrides(P.PretrainConfig(), overrides)
    print(f"devices: {jax.devices()} | jax {jax.__version__}", flush=True)
    results = []
    for v in args.variants.split(","):
        cfg = P.apply_overrides(base, [f"no_kin={'true' if v == 'no_kin' else 'false'}"])
        r = bench(cfg, args.steps)
        print(json.dumps(r), flush=True)
        results.append(r)
    if args.out:
        Path(args.out).write_text(json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
