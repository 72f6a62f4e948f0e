"""The interaction-field network f_theta (paper Sec. III-E, Fig. 2).

One sample at a time (``jax.vmap`` adds the batch): robot descriptors F^R [N, D_R] at the
pre-grasp keypoints P0 [N, 3], the object's primitives [G] -> y [N, G] = log(1 + M^), so the
predicted field M^ = expm1(y) is non-negative by construction (softplus output).

* Object branch: per-primitive embedding of (mu - centroid, R, log sigma, n); ``local_blocks``
  attention blocks over the k-NN graph of centres with relative-position and relative-scale edge
  features; ``global_blocks`` self-attention blocks -> F^O [G, d].
* Robot tokens: a projection of F^R plus an embedding of P0 - centroid (the encoder centres its
  input, so without it the network would not know where the hand starts).
* Bidirectional cross-attention (``cross_blocks``), as in DRO.
* CVAE: the posterior q(z | grasp) reads the descriptors and positions of the grasp-state
  keypoints P_e(q*) against F^O; the prior is N(0, I). With ``z_tokens`` z is also added to the
  robot tokens before the cross-attention.
* Pairwise MLP over [F~R_i, F~O_j, z], its first layer factorised (A F~R_i + B F~O_j + C z), so the
  N x G pass costs O((N + G) d h + N G h h2).
"""
from __future__ import annotations

import dataclasses

import flax.linen as nn
import jax
import jax.numpy as jnp

from mango_jax.fields import PrimitiveSet


@dataclasses.dataclass(frozen=True)
class FieldNetConfig:
    """Sizes. About 1.5M parameters at the defaults (the paper's PyTorch model has 29.5M): width 128
    keeps the N x G = 65,536-pair head cheap enough for 150 epochs in well under an hour on one
    GPU, and the object branch at 16 neighbours covers a primitive's surface patch (G = 256)."""
    d: int = 128                     # token width
    heads: int = 4
    knn: int = 16                    # neighbours in the object's local attention
    local_blocks: int = 2
    global_blocks: int = 1
    cross_blocks: int = 2
    dz: int = 64                     # CVAE latent size
    pair_hidden: tuple[int, ...] = (128, 64)
    ffn_mult: int = 2
    # Also add a projection of z to every robot token before the cross-attention, so the latent
    # can say which keypoints touch (off: z enters only the pair head, one vector for every pair).
    z_tokens: bool = False


class FFN(nn.Module):
    d: int
    mult: int

    @nn.compact
    def __call__(self, x):
        h = nn.LayerNorm()(x)
        return x + nn.Dense(self.d)(nn.gelu(nn.Dense(self.d * self.mult)(h)))


class LocalAttention(nn.Module):
    """Attention of each primitive over its k nearest neighbours with edge features.
    h [G, d], idx [G, k] int32, edge [G, k, E] -> [G, d]."""
    d: int
    heads: int
    mult: int

    @nn.compact
    def __call__(self, h, idx, edge):
        x = nn.LayerNorm()(h)
        dh = self.d // self.heads
        e = nn.Dense(self.d)(nn.gelu(nn.Dense(self.d)(edge)))                 # [G, k, d]
        q = nn.Dense(self.d)(x).reshape(-1, self.heads, dh)                   # [G, H, dh]
        xn = x[idx]                                                           # [G, k, d]
        k = (nn.Dense(self.d)(xn) + e).reshape(*idx.shape, self.heads, dh)    # [G, k, H, dh]
        v = (nn.Dense(self.d)(xn) + e).reshape(*idx.shape, self.heads, dh)
        a = jax.nn.softmax(jnp.einsum("ghc,gkhc->ghk", q, k) / jnp.sqrt(dh), axis=-1)
        out = jnp.einsum("ghk,gkhc->ghc", a, v).reshape(-1, self.d)
        return FFN(self.d, self.mult)(h + nn.Dense(self.d)(out))


class Attention(nn.Module):
    """Pre-norm (cross- or self-) attention block with FFN: x [A, d] attends to y [B, d]."""
    d: int
    heads: int
    mult: int

    @nn.compact
    def __call__(self, x, y=None):
        xn = nn.LayerNorm()(x)
        yn = xn if y is None else nn.LayerNorm()(y)
        out = nn.MultiHeadDotProductAttention(num_heads=self.heads, qkv_features=self.d,
                                              out_features=self.d)(xn, yn)
        return FFN(self.d, self.mult)(x + out)


def knn(mu: jax.Array, k: int) -> jax.Array:
    """Indices [G, k] of each centre's k nearest other centres (mu [G, 3])."""
    d2 = jnp.sum(jnp.square(mu[:, None] - mu[None]), -1)
    d2 = d2 + jnp.eye(mu.shape[0]) * 1e9
    return jax.lax.top_k(-d2, k)[1]


class FieldNet(nn.Module):
    cfg: FieldNetConfig = FieldNetConfig()

    def setup(self):
        c = self.cfg
        self.obj_in = nn.Dense(c.d)
        self.obj_in2 = nn.Dense(c.d)
        self.local = [LocalAttention(c.d, c.heads, c.ffn_mult) for _ in range(c.local_blocks)]
        self.glob = [Attention(c.d, c.heads, c.ffn_mult) for _ in range(c.global_blocks)]
        self.rob_in = nn.Dense(c.d)
        self.rob_pos = nn.Dense(c.d)
        self.rob_pos2 = nn.Dense(c.d)
        if c.z_tokens:
            self.rob_z = nn.Dense(c.d)
        self.r2o = [Attention(c.d, c.heads, c.ffn_mult) for _ in range(c.cross_blocks)]
        self.o2r = [Attention(c.d, c.heads, c.ffn_mult) for _ in range(c.cross_blocks)]
        self.post_in = nn.Dense(c.d)
        self.post_pos = nn.Dense(c.d)
        self.post_att = Attention(c.d, c.heads, c.ffn_mult)
        self.post_out = nn.Dense(2 * c.dz)
        self.post_hid = nn.Dense(c.d)
        h = c.pair_hidden
        self.pair_r, self.pair_o, self.pair_z = nn.Dense(h[0]), nn.Dense(h[0], use_bias=False), \
            nn.Dense(h[0], use_bias=False)
        self.pair_rest = [nn.Dense(w) for w in h[1:]] + [nn.Dense(1)]

    # -- object branch ---------------------------------------------------------------------
    def encode_object(self, prims: PrimitiveSet) -> tuple[jax.Array, jax.Array]:
        """prims (G) -> (F^O [G, d], centroid [3])."""
        c = jnp.mean(prims.mu, axis=0)
        rel = prims.mu - c
        ls = jnp.log(prims.sigma)
        feat = jnp.concatenate([rel / 0.1, prims.rot.reshape(-1, 9), ls - jnp.log(0.01),
                                prims.normal], -1)
        h = self.obj_in2(nn.gelu(self.obj_in(feat)))
        idx = knn(prims.mu, self.cfg.knn)
        d = prims.mu[idx] - prims.mu[:, None]                                  # [G, k, 3]
        edge = jnp.concatenate([d / 0.02, ls[idx] - ls[:, None],
                                jnp.sum(d * prims.normal[:, None], -1, keepdims=True) / 0.005,
                                jnp.sum(prims.normal[idx] * prims.normal[:, None], -1, keepdims=True)],
                               -1)
        for blk in self.local:
            h = blk(h, idx, edge)
        for blk in self.glob:
            h = blk(h)
        return h, c

    def _robot_tokens(self, fr, p, c):
        return self.rob_in(fr) + self.rob_pos2(nn.gelu(self.rob_pos((p - c) / 0.1)))

    def context(self, fr0, p0, fo, c, z):
        """Bidirectional cross-attention -> (F~R [N, d], F~O [G, d]); z [dz] (read if z_tokens)."""
        r = self._robot_tokens(fr0, p0, c)
        if self.cfg.z_tokens:
            r = r + self.rob_z(z)
        o = fo
        for a, b in zip(self.r2o, self.o2r):
            r, o = a(r, o), b(o, r)
        return r, o

    def posterior(self, fr_star, p_star, fo, c):
        """q(z | grasp): (mean [dz], log variance [dz]) from the grasp-state keypoints."""
        t = self.post_in(fr_star) + self.post_pos((p_star - c) / 0.1)
        t = self.post_att(t, fo)
        pooled = jnp.concatenate([t.mean(0), t.max(0)])
        out = self.post_out(nn.gelu(self.post_hid(pooled)))
        mu, logvar = jnp.split(out, 2)
        return mu, jnp.clip(logvar, -10.0, 10.0)

    def decode(self, r, o, z):
        """Pairwise head: F~R [N, d], F~O [G, d], z [dz] -> y [N, G] = log1p(M^) >= 0."""
        h = self.pair_r(r)[:, None] + self.pair_o(o)[None] + self.pair_z(z)
        for layer in self.pair_rest:
            h = layer(nn.gelu(h))
        return nn.softplus(h[..., 0])

    # -- entry points ------------------------------------------------------------------------
    def __call__(self, fr0, p0, prims: PrimitiveSet, fr_star, p_star, eps):
        """Training pass (posterior z = mu + sigma * eps): -> (y [N, G], z_mean, z_logvar)."""
        fo, c = self.encode_object(prims)
        mu, logvar = self.posterior(fr_star, p_star, fo, c)
        z = mu + jnp.exp(0.5 * logvar) * eps
        r, o = self.context(fr0, p0, fo, c, z)
        return self.decode(r, o, z), mu, logvar

    def sample(self, fr0, p0, prims: PrimitiveSet, z):
        """Inference with z [dz] from the prior N(0, I) -> y [N, G] = log1p(M^)."""
        fo, c = self.encode_object(prims)
        r, o = self.context(fr0, p0, fo, c, z)
        return self.decode(r, o, z)
