"""Synthesis speed of the main job (field network + realisation, no simulation), issue 19 item 5.

    python experiments/bench_realise.py [--hands shadowhand,allegro,barrett,sharpawave]
        [--object ycb+mustard_bottle] [--batches 100,1000] [--repeats 3] [--restarts 1]
        [--set target_steps=800 lambda_target=300] [--out results.json]

Times ``jax.jit(mango_jax.synthesize)`` with the committed release and the default RealiseConfig
(``--restarts K``: K starts per grasp, each batch's grasps/s counts the n grasps kept, not the K n runs):
the first call (compilation included) and then the best of ``--repeats`` calls on new keys.
Prints one JSON line per (hand, batch): grasps/s, ms per batch, compile s, device.
``--reference-field`` times the field as it was computed before the fused form (R^T (p - mu) by
einsum, then the norm), to measure what that change bought; run each arm in its own process.
"""
from __future__ import annotations

import argparse
import json
import time

import jax

import mango_jax as mj
from mango_jax.assets import fileio


def einsum_field(points, prims, kind="mahalanobis", eps=1e-12):
    """mango_jax.fields.field before the fused form (the same values to float rounding)."""
    import jax.numpy as jnp
    from mango_jax import fields
    if kind == "mahalanobis":
        u = fields.local_coords(points, prims, precision=None) / prims.sigma[None]   # JAX's default, as then
    else:
        u = points[:, None, :] - prims.mu[None]
    return jnp.sqrt(jnp.sum(jnp.square(u), axis=-1) + eps)


def bench(fm, hm, prims, batch: int, repeats: int, cfg=None) -> dict:
    fn = jax.jit(mj.synthesize, static_argnames=("n", "cfg"))
    t = time.perf_counter()
    jax.block_until_ready(fn(fm, hm, prims, jax.random.key(0), n=batch, cfg=cfg))
    compile_s = time.perf_counter() - t
    best = float("inf")
    for r in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(fn(fm, hm, prims, jax.random.key(1 + r), n=batch, cfg=cfg))
        best = min(best, time.perf_counter() - t)
    return dict(batch=batch, ms_per_batch=round(1e3 * best, 2), grasps_per_s=round(batch / best, 1),
                first_call_s=round(compile_s, 2))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--hands", default="shadowhand,allegro,barrett,sharpawave")
    p.add_argument("--object", default="ycb+mustard_bottle")
    p.add_argument("--batches", default="100,1000")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--restarts", type=int, default=1, help="starts per grasp (RealiseConfig.restarts)")
    p.add_argument("--set", nargs="*", default=[],
                   help="RealiseConfig overrides key=value, e.g. target_steps=800 lambda_target=300")
    p.add_argument("--out", default=None)
    p.add_argument("--record", default=None, help="also write a results record (eval.records) here")
    p.add_argument("--reference-field", action="store_true",
                   help="time the einsum field of before the fused form instead of fields.field")
    p.add_argument("--device-note", default="", help="the record's device text, after the device kind")
    a = p.parse_args(argv)
    batches = [int(b) for b in a.batches.split(",") if b]
    if a.reference_field:      # before anything is traced (jit caches the traced functions)
        from mango_jax import fields
        fields.field = einsum_field
    if a.out:
        fileio.ensure_writable(a.out, "--out", is_dir=False)
    if a.restarts < 1:
        p.error(f"--restarts must be >= 1, got {a.restarts}")
    fm = mj.load_field_model()
    from mango_jax.optim import RealiseConfig
    from mango_jax import config as config_lib
    cfg = None if a.restarts == 1 and not a.set else config_lib.apply_overrides(
        RealiseConfig(field=fm.cfg.fields, restarts=a.restarts), a.set)
    prims = mj.load_primitives(a.object)
    dev = jax.devices()[0]
    rows = []
    for h in [h for h in a.hands.split(",") if h]:
        hm = mj.hand_model(mj.load_hand(h))
        for b in batches:
            r = dict(hand=h, object=a.object, device=dev.device_kind, platform=dev.platform,
                     restarts=a.restarts, **bench(fm, hm, prims, b, a.repeats, cfg))
            print(json.dumps(r), flush=True)
            rows.append(r)
            if a.out:      # after every row: a call cut short keeps what it measured
                fileio.atomic_write(a.out, json.dumps(rows, indent=1))
    if a.out:
        fileio.atomic_write(a.out, json.dumps(rows, indent=1))
    if a.record:
        import shlex
        import sys
        from mango_jax.eval import records
        cols = ["hand", "batch", "grasps/s", "ms per batch", "first call (s, compilation included)"]
        records.write_record(
            a.record, command="python experiments/bench_realise.py " + " ".join(
                shlex.quote(x) for x in (argv if argv is not None else sys.argv[1:])),
            device=f"{dev.device_kind} ({dev.platform}){', ' + a.device_note if a.device_note else ''}",
            columns=cols, rows=[[r["hand"], r["batch"], r["grasps_per_s"], r["ms_per_batch"],
                                 r["first_call_s"]] for r in rows],
            numbers=dict(rows=rows), note=f"object {a.object}, best of {a.repeats} calls after the first, "
            f"{a.restarts} start(s) per grasp" + (f", RealiseConfig {' '.join(a.set)}" if a.set else "")
            + (", the einsum field of before the fused form" if a.reference_field else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
