"""The Mahalanobis field's value and gradient, fused form against the einsum form it replaced.

    python -m experiments.bench_field_fused [--object ycb+mustard_bottle] [--batch 64] [--repeats 5]

Times jit(vmap(value_and_grad)) of L_guide's core (mean relu(log1p M - log1p M^)) over a batch of
N = 256 keypoints near the object's surface, with ``mango_jax.fields.field`` and with
``bench_realise.einsum_field`` (the code before), and prints both, their largest relative
difference and each one's largest relative error to the field in float64. The end-to-end figure is ``bench_realise.py`` with and without ``--reference-field``.
"""
from __future__ import annotations

import argparse
import json
import time

import jax
import jax.numpy as jnp
import numpy as np

import mango_jax as mj
from mango_jax import fields
try:                       # python -m experiments.bench_field_fused (make bench)
    from experiments.bench_realise import einsum_field
except ImportError:        # python experiments/bench_field_fused.py
    from bench_realise import einsum_field


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--object", default="ycb+mustard_bottle")
    p.add_argument("--batch", type=int, default=64)
    p.add_argument("--repeats", type=int, default=5)
    a = p.parse_args(argv)
    prims = mj.load_primitives(a.object)
    rng = np.random.default_rng(0)
    mu = np.asarray(prims.mu)
    pts = mu[rng.integers(0, len(mu), (a.batch, 256))] + rng.normal(0, 0.01, (a.batch, 256, 3))
    pts = jnp.asarray(pts, jnp.float32)
    m_hat = jnp.asarray(rng.uniform(0, 30, (a.batch, 256, len(mu))), jnp.float32)
    out, vals = {}, {}
    for name, f in (("einsum", einsum_field), ("fused", fields.field)):
        loss = lambda q, m, f=f: jnp.mean(jax.nn.relu(jnp.log1p(f(q, prims)) - jnp.log1p(m)))
        vg = jax.jit(jax.vmap(jax.value_and_grad(loss)))
        jax.block_until_ready(vg(pts, m_hat))
        best = min(_timed(vg, pts, m_hat) for _ in range(a.repeats))
        out[name] = round(1e3 * best, 2)
        vals[name] = jax.vmap(lambda q, f=f: f(q, prims))(pts)
    rel = float(jnp.max(jnp.abs(vals["fused"] - vals["einsum"]) / (vals["einsum"] + 1e-6)))
    # which arm is off when they differ: each against the field in float64 on the host (a GPU may
    # run float32 matmuls, the einsum's form, in TF32)
    ref = _field64(np.asarray(pts, np.float64), prims)
    err = {k: float(np.max(np.abs(np.asarray(v, np.float64) - ref) / (ref + 1e-6))) for k, v in vals.items()}
    print(json.dumps(dict(object=a.object, batch=a.batch, device=jax.devices()[0].device_kind,
                          ms_einsum=out["einsum"], ms_fused=out["fused"],
                          speedup=round(out["einsum"] / out["fused"], 2), max_rel_diff=rel,
                          max_rel_err_einsum=err["einsum"], max_rel_err_fused=err["fused"])))
    return 0


def _field64(pts: np.ndarray, prims) -> np.ndarray:
    """The Mahalanobis field in float64: pts [B, N, 3] -> [B, N, G]."""
    mu, rot, sig = (np.asarray(x, np.float64) for x in (prims.mu, prims.rot, prims.sigma))
    u = np.einsum("gji,bngj->bngi", rot, pts[:, :, None, :] - mu) / sig
    return np.sqrt(np.sum(u * u, axis=-1) + 1e-12)


def _timed(fn, *args) -> float:
    t = time.perf_counter()
    jax.block_until_ready(fn(*args))
    return time.perf_counter() - t


if __name__ == "__main__":
    raise SystemExit(main())
