"""Morpho-kinematic robot encoder and its pretraining losses (paper Sec. III-D).

Networks (Flax linen, pure ``apply`` functions):

* :class:`RobotEncoder` ``E_robot``: DGCNN-style EdgeConv stack over a k-NN graph of the hand
  keypoints, ``P [..., K, 3] -> Phi [..., K, D]`` (D = 512). Per keypoint, so descriptors permute
  with the points.
* :class:`FkDecoder` ``D_fk``: ``(Phi [..., K, D], target configuration) -> P_hat [..., K, 3]``.

How ``D_fk`` takes ``q`` for hands of any DoF (the paper only says "conditions on q"): a padded
q vector would give the same slot different joints on different hands and would not exist for a
hand with more joints than the padding. Instead the target configuration enters per keypoint, in
a form every hand shares:

* the wrist: ``q`` starts with the 6 wrist DoF for every hand, and their effect is a rigid motion
  of the palm body. ``D_fk`` predicts each keypoint in the palm frame and maps it to the world
  with the palm pose at the target ``q``, read from MJX forward kinematics (:class:`PalmFrame`).
* the finger joints: keypoint ``i`` on body ``b`` receives the joints on the kinematic chain from
  ``b`` towards the palm, nearest first, padded to ``chain_depth`` slots:
  ``(sin q_j, cos q_j, 2 (q_j - lo_j)/(hi_j - lo_j) - 1, 1)`` per real joint, zeros per pad
  (:func:`chain_code`). Slot 0 is always "the joint that moves this link", on any hand.

The decoder is never told the source configuration, so it can only succeed if ``phi_i`` carries
where keypoint ``i`` sits relative to the joints that move it: the kinematic awareness the paper
asks of the descriptors.

Losses (exactly the paper's, sums over keypoints as written; batch mean outside):

* :func:`morph_logits` / :func:`morph_loss`: geometry-aware contrastive loss,
  ``z_ij = log(tanh d_ij / max_k tanh d_ik + delta_ij) + S_ij / tau``,
  ``L_morph = -sum_i log softmax_j(z_ij)[i]``.
* :func:`contact_weights`: ``w_i = (c_i + alpha) / mean_j(c_j + alpha)``; uniform without prior.
* :func:`kin_loss`: ``L_kin = sum_i w_i (|p1_hat_i - p1_i|^2 + |p2_hat_i - p2_i|^2)``.

Units: positions in metres. The networks see ``P / length_scale`` and the decoder emits
``length_scale * y`` so that activations are O(1) for a hand-sized object.
"""
from __future__ import annotations

import dataclasses
import flax.linen as nn
import flax.struct
import jax
import jax.numpy as jnp
import numpy as np

from mango_jax.rotations import PRECISION

__all__ = [
    "EncoderConfig", "DecoderConfig", "RobotEncoder", "FkDecoder", "PalmFrame",
    "morph_logits", "morph_loss", "kin_loss", "contact_weights", "match_ranks",
    "chain_index", "chain_code", "CHAIN_FEATURES", "param_count", "cosine_similarity",
]

CHAIN_FEATURES = 4  # (sin q, cos q, normalised q, valid) per chain slot
_EPS = 1e-12


@dataclasses.dataclass(frozen=True)
class EncoderConfig:
    """E_robot. Widths follow DGCNN/DRO (64, 64, 128, 256 EdgeConv, 512 output), k from DRO."""
    k: int = 32                                   # neighbours per keypoint (self included)
    widths: tuple[int, ...] = (64, 64, 128, 256)  # EdgeConv output widths
    dim: int = 512                                # descriptor width D (paper: 512)
    dynamic_graph: bool = False                   # recompute k-NN in feature space per layer (DGCNN)
    length_scale: float = 0.1                     # metres per network unit (input P / length_scale)
    center: bool = True                           # subtract the keypoint centroid (translation invariance)


@dataclasses.dataclass(frozen=True)
class DecoderConfig:
    """D_fk: per-keypoint MLP on (phi_i, mean_i phi, chain code of the target q)."""
    hidden: tuple[int, ...] = (512, 256, 128)
    chain_depth: int = 8                          # joint slots per keypoint (longest seen chain: 7)


def _leaky(x):
    return nn.leaky_relu(x, negative_slope=0.2)


def knn_indices(x: jax.Array, k: int) -> jax.Array:
    """k nearest neighbours (self included) of each point.

    Args:
      x: [B, K, C] points or features.
      k: neighbours, static, k <= K.
    Returns:
      [B, K, k] int32 indices into K, nearest first.
    """
    d2 = jnp.sum(jnp.square(x[:, :, None, :] - x[:, None, :, :]), axis=-1)  # [B, K, K]
    return jax.lax.top_k(-jax.lax.stop_gradient(d2), k)[1]


def _gather(h: jax.Array, idx: jax.Array) -> jax.Array:
    """h [B, K, C], idx [B, K, k] -> [B, K, k, C]."""
    return jax.vmap(lambda hb, ib: hb[ib])(h, idx)


class EdgeConv(nn.Module):
    """EdgeConv with a linear + LeakyReLU edge function, then LayerNorm per point:

    h_i' = norm(max_j act(W [h_i, h_j - h_i] + b)) over the k-NN graph.

    W [h_i, h_j - h_i] = A h_i + N h_j with A = W_1 - W_2, N = W_2, and the activation is
    increasing, so max_j act(A h_i + b + N h_j) = act(A h_i + b + max_j N h_j): both matmuls run
    per point ([B, K, C]) and only a gather-max touches the edges (k times fewer FLOPs and no
    [B, K, k, W] activations kept for the backward pass). DGCNN normalises edges with BatchNorm;
    LayerNorm on the aggregated point features keeps ``apply`` free of batch statistics.
    """
    width: int
    norm: bool = True

    @nn.compact
    def __call__(self, h: jax.Array, idx: jax.Array) -> jax.Array:  # [B,K,C], [B,K,k] -> [B,K,W]
        centre = nn.Dense(self.width, name="centre")(h)                 # [B, K, W] (has the bias)
        neigh = nn.Dense(self.width, use_bias=False, name="neigh")(h)   # [B, K, W]
        y = _leaky(centre + jnp.max(_gather(neigh, idx), axis=2))
        return nn.LayerNorm(name="norm")(y) if self.norm else y


class RobotEncoder(nn.Module):
    """E_robot: keypoint positions -> per-keypoint descriptors.

    Call: ``points [..., K, 3]`` (metres, any frame) -> ``Phi [..., K, D]`` float32.
    With ``center`` the input is taken relative to its centroid: descriptors do not depend on
    where the hand is, only on its shape and orientation (the wrist pose is sampled too).
    The first EdgeConv has no LayerNorm, so that the hand's scale and keypoint spacing reach the
    network unnormalised. Batch-free normalisation keeps ``apply`` a pure function of one hand.
    """
    cfg: EncoderConfig = EncoderConfig()

    @nn.compact
    def __call__(self, points: jax.Array) -> jax.Array:
        cfg = self.cfg
        if points.ndim < 2 or points.shape[-1] != 3:
            raise ValueError(f"RobotEncoder: points must be [..., K, 3], got shape {points.shape}")
        lead, n = points.shape[:-2], points.shape[-2]
        if cfg.k > n:
            raise ValueError(f"RobotEncoder: k={cfg.k} neighbours but only K={n} keypoints; "
                             "lower encoder.k")
        x = points.reshape((-1, n, 3)).astype(jnp.float32)
        if cfg.center:
            x = x - x.mean(axis=1, keepdims=True)
        x = x / cfg.length_scale
        idx = knn_indices(x, cfg.k)
        h, feats = x, []
        for layer, width in enumerate(cfg.widths):
            if cfg.dynamic_graph and layer > 0:
                idx = knn_indices(h, cfg.k)
            h = EdgeConv(width, norm=layer > 0, name=f"edge{layer}")(h, idx)
            feats.append(h)
        local = jnp.concatenate(feats, axis=-1)                           # [B, K, sum(widths)]
        glob = jnp.broadcast_to(local.mean(axis=1, keepdims=True), local.shape)
        y = nn.Dense(cfg.dim, name="fuse")(jnp.concatenate([local, glob], axis=-1))
        y = _leaky(nn.LayerNorm(name="fuse_norm")(y))
        y = nn.Dense(cfg.dim, name="out")(y)
        return y.reshape(lead + (n, cfg.dim))


@flax.struct.dataclass
class PalmFrame:
    """Pose of the body moved by the 6 wrist DoF: world = rot @ local + pos.

    rot: [..., 3, 3] float32; pos: [..., 3] float32 metres.
    """
    rot: jax.Array
    pos: jax.Array


class FkDecoder(nn.Module):
    """D_fk: descriptors + target configuration -> keypoint positions at that configuration.

    Call: ``phi [..., K, D]``, ``code [..., K, chain_depth, CHAIN_FEATURES]`` (:func:`chain_code` of
    the target q), ``palm`` (:class:`PalmFrame` [...] of the target q) -> ``[..., K, 3]`` metres, world.
    """
    cfg: DecoderConfig = DecoderConfig()
    length_scale: float = 0.1

    @nn.compact
    def __call__(self, phi: jax.Array, code: jax.Array, palm: PalmFrame) -> jax.Array:
        n, dim = phi.shape[-2:]
        if code.shape[-3:] != (n, self.cfg.chain_depth, CHAIN_FEATURES):
            raise ValueError(f"FkDecoder: code must be [..., K={n}, {self.cfg.chain_depth}, "
                             f"{CHAIN_FEATURES}], got {code.shape}")
        glob = jnp.broadcast_to(phi.mean(axis=-2, keepdims=True), phi.shape)
        code = code.reshape(code.shape[:-2] + (-1,))
        h = jnp.concatenate([phi, glob, code.astype(phi.dtype)], axis=-1)
        for layer, width in enumerate(self.cfg.hidden):
            h = _leaky(nn.LayerNorm(name=f"norm{layer}")(nn.Dense(width, name=f"dense{layer}")(h)))
        local = self.length_scale * nn.Dense(3, name="out")(h)             # [..., K, 3] palm frame
        # the palm-frame points back to the world frame in full float32
        return jnp.einsum("...ij,...kj->...ki", palm.rot, local, precision=PRECISION) + palm.pos[..., None, :]


# ----------------------------------------------------------------------------------- chain code

def chain_index(body_parentid: np.ndarray, jnt_bodyid: np.ndarray, jnt_qposadr: np.ndarray,
                keypoint_body: np.ndarray, n_wrist: int, depth: int) -> np.ndarray:
    """qpos addresses of the joints moving each keypoint, nearest first (host-side, static).

    Joints with qpos address < n_wrist (the wrist DoF) are left out: the palm frame carries them.
    Args:
      body_parentid: [nbody] int, MuJoCo model.body_parentid.
      jnt_bodyid, jnt_qposadr: [njnt] int, MuJoCo model fields (1-DoF joints).
      keypoint_body: [K] int body id of each keypoint.
      n_wrist: number of leading wrist qpos entries (6).
      depth: slots per keypoint.
    Returns:
      [K, depth] int32, qpos address or -1 for an empty slot.
    Raises ValueError when a chain is longer than ``depth`` (raise decoder.chain_depth).
    """
    body_parentid, jnt_bodyid = np.asarray(body_parentid), np.asarray(jnt_bodyid)
    jnt_qposadr = np.asarray(jnt_qposadr)
    out = np.full((len(keypoint_body), depth), -1, np.int32)
    for i, b in enumerate(np.asarray(keypoint_body)):
        chain, body = [], int(b)
        while body > 0:
            # Several joints on one body: the later one is applied last, so it is "nearer".
            for j in np.flatnonzero(jnt_bodyid == body)[::-1]:
                if jnt_qposadr[j] >= n_wrist:
                    chain.append(int(jnt_qposadr[j]))
            body = int(body_parentid[body])
        if len(chain) > depth:
            raise ValueError(f"keypoint {i} (body {b}) is moved by {len(chain)} joints but "
                             f"decoder.chain_depth={depth}; raise --config.decoder.chain_depth")
        out[i, :len(chain)] = chain
    return out


def chain_code(q: jax.Array, index: jax.Array, q_lower: jax.Array, q_upper: jax.Array) -> jax.Array:
    """Hand-agnostic per-keypoint view of a configuration.

    Args:
      q: [..., Q] configuration (MuJoCo qpos).
      index: [K, S] int32 from :func:`chain_index` (-1 = empty slot).
      q_lower, q_upper: [Q] joint limits.
    Returns:
      [..., K, S, CHAIN_FEATURES] float32: (sin q_j, cos q_j, 2 (q_j-lo)/(hi-lo) - 1, 1), zeros
      in empty slots.
    """
    valid = index >= 0
    safe = jnp.where(valid, index, 0)
    qj = q[..., safe]                                                     # [..., K, S]
    lo, hi = q_lower[safe], q_upper[safe]
    u = 2.0 * (qj - lo) / jnp.maximum(hi - lo, 1e-6) - 1.0
    feats = jnp.stack([jnp.sin(qj), jnp.cos(qj), u, jnp.ones_like(qj)], axis=-1)
    return jnp.where(valid[..., None], feats, 0.0).astype(jnp.float32)


# ---------------------------------------------------------------------------------------- losses

def _unit(x: jax.Array) -> jax.Array:
    return x / jnp.maximum(jnp.linalg.norm(x, axis=-1, keepdims=True), 1e-8)


def cosine_similarity(phi1: jax.Array, phi2: jax.Array) -> jax.Array:
    """S_ij = cos(phi1_i, phi2_j): [..., K, D], [..., K, D] -> [..., K, K]."""
    return jnp.einsum("...id,...jd->...ij", _unit(phi1), _unit(phi2))


def morph_logits(phi1: jax.Array, phi2: jax.Array, p1: jax.Array, tau: float = 0.1) -> jax.Array:
    """Geometry-aware contrastive logits z_ij (paper Eq. for L_morph).

    Args:
      phi1, phi2: [..., K, D] descriptors of configurations 1 and 2.
      p1: [..., K, 3] keypoints of configuration 1 (metres); no gradient flows into them.
      tau: temperature.
    Returns:
      [..., K, K] z_ij = log(tanh d_ij / max_k tanh d_ik + delta_ij) + S_ij / tau. Coincident
      keypoints (d_ij = 0, i != j) get log(1e-12) ~ -27.6 instead of -inf.
    """
    p1 = jax.lax.stop_gradient(p1)
    diff = p1[..., :, None, :] - p1[..., None, :, :]
    d2 = jnp.sum(jnp.square(diff), axis=-1)
    d = jnp.where(d2 > 0, jnp.sqrt(jnp.where(d2 > 0, d2, 1.0)), 0.0)    # safe norm
    t = jnp.tanh(d)
    ratio = t / jnp.maximum(t.max(axis=-1, keepdims=True), _EPS)
    eye = jnp.eye(p1.shape[-2], dtype=ratio.dtype)
    return jnp.log(jnp.maximum(ratio + eye, _EPS)) + cosine_similarity(phi1, phi2) / tau


def morph_loss(phi1: jax.Array, phi2: jax.Array, p1: jax.Array, tau: float = 0.1) -> jax.Array:
    """L_morph = -sum_i log(exp z_ii / sum_j exp z_ij). Inputs as :func:`morph_logits`; -> [...]."""
    z = morph_logits(phi1, phi2, p1, tau)
    logp = z - jax.nn.logsumexp(z, axis=-1, keepdims=True)
    return -jnp.sum(jnp.diagonal(logp, axis1=-2, axis2=-1), axis=-1)


def contact_weights(prior: np.ndarray | None, n: int, alpha: float = 0.1) -> np.ndarray:
    """Per-keypoint weights w_i = (c_i + alpha) / mean_j (c_j + alpha); ones when prior is None.

    Args:
      prior: [K] contact prior in [0, 1] or None.
      n: K, checked against the prior.
    Returns:
      [K] float32, mean 1.
    """
    if prior is None:
        return np.ones(n, np.float32)
    c = np.asarray(prior, np.float64)
    if c.shape != (n,):
        raise ValueError(f"contact prior must have shape [K]=({n},), got {c.shape}")
    if not np.all(np.isfinite(c)) or c.min() < 0 or c.max() > 1:
        raise ValueError("contact prior must be finite and in [0, 1] "
                         f"(got min {c.min()}, max {c.max()}); regenerate it (graspdata stage)")
    w = (c + alpha) / np.mean(c + alpha)
    return w.astype(np.float32)


def kin_loss(p1_hat: jax.Array, p1: jax.Array, p2_hat: jax.Array, p2: jax.Array,
             w: jax.Array) -> jax.Array:
    """L_kin = sum_i w_i (|p1_hat_i - p1_i|^2 + |p2_hat_i - p2_i|^2).

    p*_hat, p*: [..., K, 3] metres (p1_hat = D_fk(Phi2, q1), p2_hat = D_fk(Phi1, q2)); w: [K].
    Returns [...] in m^2.
    """
    e1 = jnp.sum(jnp.square(p1_hat - p1), axis=-1)
    e2 = jnp.sum(jnp.square(p2_hat - p2), axis=-1)
    return jnp.sum(w * (e1 + e2), axis=-1)


def match_ranks(phi1: jax.Array, phi2: jax.Array) -> jax.Array:
    """Rank (1 = best) of each keypoint's true partner among configuration 2's descriptors.

    phi1, phi2: [..., K, D] -> [..., K] int32; rank_i = 1 + #{j : S_ij > S_ii}.
    """
    s = cosine_similarity(phi1, phi2)
    diag = jnp.diagonal(s, axis1=-2, axis2=-1)[..., None]
    return 1 + jnp.sum(s > diag, axis=-1).astype(jnp.int32)


def param_count(params) -> int:
    """Number of scalars in a parameter pytree."""
    return int(sum(np.size(x) for x in jax.tree_util.tree_leaves(params)))
