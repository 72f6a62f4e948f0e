"""FK throughput: poses/s of jit(vmap(keypoints_world)) per hand and batch size.

    python experiments/bench_fk.py [--batches 1024,16384] [--out results.json]
Prints one JSON line per (hand, batch) and the device it ran on.
"""
from __future__ import annotations

import argparse
import json
import time

import jax

from mango_jax import hands
from mango_jax.assets import fileio
from mango_jax.hands import kinematics


def bench(hand, batch: int, repeats: int = 5) -> float:
    f = jax.jit(jax.vmap(kinematics.keypoints_world, in_axes=(None, None, 0)))
    q = kinematics.sample_q(jax.random.PRNGKey(0), hand, (batch,))
    f(hand.mjx_model, hand.keypoints, q).block_until_ready()  # compile
    t = time.perf_counter()
    for _ in range(repeats):
        out = f(hand.mjx_model, hand.keypoints, q)
    out.block_until_ready()
    return batch * repeats / (time.perf_counter() - t)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--batches", default="1,256,4096")
    p.add_argument("--hands", default=",".join(hands.list_hands()))
    p.add_argument("--out", default=None)
    args = p.parse_args()
    rows = []
    dev = jax.devices()[0]
    for name in args.hands.split(","):
        hand = hands.load_hand(name)
        for b in map(int, args.batches.split(",")):
            r = dict(hand=name, batch=b, poses_per_s=round(bench(hand, b)),
                     device=f"{dev.platform}:{dev.device_kind}", jax=jax.__version__)
            print(json.dumps(r), flush=True)
            rows.append(r)
    if args.out:
        fileio.atomic_write(args.out, json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
