"""Checked entry points of the public API (``mango_jax.<name>``): shapes and dtypes are checked
at trace time, so a wrong argument raises one error naming it instead of failing deep in XLA."""
from __future__ import annotations

import os
from pathlib import Path

import jax
import jax.numpy as jnp

from mango_jax import fields
from mango_jax.hands import handmodel
from mango_jax.dataset import field_data


def _check(name: str, x, shape_tail: tuple[int, ...], what: str) -> jax.Array:
    x = jnp.asarray(x)
    if not jnp.issubdtype(x.dtype, jnp.floating):
        raise TypeError(f"{name} must be a float array ({what}), got dtype {x.dtype}")
    if x.ndim < len(shape_tail) or tuple(x.shape[x.ndim - len(shape_tail):]) != shape_tail:
        raise ValueError(f"{name} must have shape [..., {', '.join(map(str, shape_tail))}] ({what}), "
                         f"got {tuple(x.shape)}")
    return x


def keypoints(hm: handmodel.HandModel, q) -> jax.Array:
    """P_e(q): q [..., Q] -> keypoints [..., N, 3] (m, object frame); jittable."""
    q = _check("q", q, (hm.nq,), f"6 wrist + {hm.nq - 6} joint values of hand {hm.name!r}")
    flat = q.reshape(-1, hm.nq)
    p = jax.vmap(lambda qi: handmodel.keypoints(hm, qi))(flat)
    return p.reshape(*q.shape[:-1], *p.shape[1:])


def load_primitives(name_or_path: str | os.PathLike, kind: str = "gaussians", g: int = 0,
                    root: str | os.PathLike | None = None) -> fields.PrimitiveSet:
    """An object's primitives as a PrimitiveSet: a benchmark name (committed fit, ``kind`` =
    gaussians | meshfit | pointcloud; ``g`` > 0 the set of that budget G under ``root``, as
    ``FieldDataConfig.primitives_g`` / ``primitives_root``) or the path of a primitives ``.npz``."""
    from mango_jax import gaussians
    p = Path(name_or_path)
    path = p if p.suffix == ".npz" else field_data.primitives_path(str(name_or_path), kind, root, g)
    if not path.is_file():
        how = (f"gaussians budgets --budgets {g}" if g and g != field_data.DEFAULT_G else "gaussians fit")
        raise FileNotFoundError(f"no primitives at {path}; fit them with "
                                f"`python -m mango_jax {how} {name_or_path}`")
    prims, _ = gaussians.load_npz(path)
    return fields.primitive_set(prims, label=str(path), expect_g=g or None)


def synthesize(model, hm: handmodel.HandModel, prims: fields.PrimitiveSet, key: jax.Array, n: int,
               cfg=None) -> tuple[jax.Array, jax.Array]:
    """n grasps of one hand on one object: q [n, Q] and the predicted fields M^ [n, N, G].

    model: a released field model (``load_field_model()``); hm: the hand's HandModel; prims: the
    object's PrimitiveSet (G as the model was trained with); cfg: optim.RealiseConfig. Each grasp
    starts from its own pre-grasp q0 (``initial_q``) with its own latent z ~ N(0, I); with
    ``cfg.restarts`` = K > 1 from K such draws, keeping the realisation of lowest final energy
    (the first draw is the K = 1 grasp, so the two settings are paired). Jittable end to end with
    ``n`` (and cfg) static: ``jax.jit(synthesize, static_argnames=("n", "cfg"))``; one
    compilation per hand serves every object of the padded shape.
    """
    from mango_jax.optim import RealiseConfig, best_of, realise_batch
    from mango_jax.train.field import predict_field
    cfg = cfg or RealiseConfig(field=model.cfg.fields)
    if prims.mu.ndim != 2 or prims.mu.shape[-1] != 3:
        raise ValueError(f"prims must be one object's PrimitiveSet with mu [G, 3], got {prims.mu.shape}")
    prims = fields.with_sigma_floor(prims, model.cfg.data.sigma_floor)   # as the model was trained
    k0, kz = jax.random.split(key)
    draw = lambda r, k: jax.random.fold_in(k, r) if r else k     # draw 0: the single-start keys
    q0 = jnp.stack([jax.vmap(lambda k: handmodel.initial_q(k, hm, prims, model.cfg.data.init))(
        jax.random.split(draw(r, k0), n)) for r in range(cfg.restarts)])                # [K, n, Q]
    z = jnp.stack([jax.random.normal(draw(r, kz), (n, model.cfg.net.dz))
                   for r in range(cfg.restarts)])                                          # [K, n, dz]
    fields_of = jax.vmap(lambda q, zi: predict_field(model, hm, prims, q, zi))           # [n, N, G]
    # one draw at a time: the pairwise decoder's activations ([n, N, G, width]) are the memory peak,
    # so K draws at once would need K times the single start's (OOM at n = 1,000, K = 4 on an H100)
    m_hat = fields_of(q0[0], z[0])[None] if cfg.restarts == 1 else jax.lax.map(lambda a: fields_of(*a), (q0, z))
    q0, m_hat = q0.reshape(-1, q0.shape[-1]), m_hat.reshape(-1, *m_hat.shape[2:])       # [K n, ...]
    q, info = realise_batch(hm, prims, m_hat, q0, cfg)
    if cfg.restarts == 1:
        return q, m_hat
    k = cfg.restarts
    q, kept = best_of(q.reshape(k, n, -1), dict(loss=info["loss"].reshape(k, n),
                                                m_hat=m_hat.reshape(k, n, *m_hat.shape[1:])))
    return q, kept["m_hat"]
