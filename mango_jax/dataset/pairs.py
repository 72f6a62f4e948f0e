"""Training data of the robot encoder (paper Sec. III-D): configuration pairs of one hand.

Each pretraining step takes one seen hand and ``batch_size`` pairs ``(q1, q2)`` drawn uniformly
within the hand's bounds, wrist pose included (:func:`mango_jax.hands.kinematics.sample_q`),
turned into keypoints by MJX forward kinematics on the device. Every hand has K keypoints, so the
batch has the same shapes for every hand: the train step compiles once, the sampler once per hand.
Host side: :func:`make_sampler` (once per hand); device side: the jitted pair sampler.
"""
from __future__ import annotations

import dataclasses
import functools
from typing import Any, Callable

import flax.struct
import jax
import jax.numpy as jnp
import numpy as np
from jax.scipy.spatial.transform import Rotation

from mango_jax import hands
from mango_jax.hands import kinematics
from mango_jax.nets.robot_encoder import PalmFrame, chain_code, chain_index, contact_weights


@flax.struct.dataclass
class PairBatch:
    """One step of data: B configuration pairs of one hand.

    p1, p2: [B, K, 3] keypoints (metres, world); code1, code2: [B, K, S, 4] chain codes;
    palm1, palm2: PalmFrame [B]; weights: [K] contact weights (mean 1).
    """
    p1: jax.Array
    p2: jax.Array
    code1: jax.Array
    code2: jax.Array
    palm1: PalmFrame
    palm2: PalmFrame
    weights: jax.Array


@flax.struct.dataclass
class HandArrays:
    """Per-hand device arrays the sampler needs (jit arguments, not closures)."""
    model: Any                      # mjx.Model
    keypoints: kinematics.Keypoints
    chain: jax.Array                # [K, S] int32 qpos addresses (-1 = empty)
    q_lower: jax.Array              # [Q]
    q_upper: jax.Array              # [Q]
    weights: jax.Array              # [K]


@dataclasses.dataclass(frozen=True, eq=False)
class HandSampler:
    """A hand's arrays plus its jitted pair sampler ``sample(key, arrays) -> PairBatch``."""
    name: str
    arrays: HandArrays
    sample: Callable[[jax.Array, HandArrays], PairBatch]

    def __call__(self, key: jax.Array) -> PairBatch:
        return self.sample(key, self.arrays)


def _palm_body(hand) -> int:
    """Body carrying the wrist DoF (qpos 0..5): its frame is the palm frame of the decoder."""
    m = hand.mj_model
    n_wrist = hand.nq - hand.n_joints
    j = int(np.flatnonzero(np.asarray(m.jnt_qposadr) == n_wrist - 1)[0])
    return int(m.jnt_bodyid[j])


def make_sampler(hand, cfg, batch_size: int | None = None) -> HandSampler:
    """Build the on-device pair sampler of one hand (``cfg``: a ``train.pretrain.PretrainConfig``;
    its batch_size, pair_max_angle, alpha and decoder.chain_depth are read).

    The contact prior is read here: uniform weights while ``hands.contact_prior`` is None,
    ``(c + alpha) / mean(c + alpha)`` once the graspdata stage has written it.
    """
    m = hand.mj_model
    n_wrist = hand.nq - hand.n_joints
    chain = chain_index(m.body_parentid, m.jnt_bodyid, m.jnt_qposadr, hand.keypoints.body,
                        n_wrist, cfg.decoder.chain_depth)
    k = int(np.shape(hand.keypoints.body)[0])
    arrays = HandArrays(
        model=hand.mjx_model,
        keypoints=jax.tree_util.tree_map(jnp.asarray, hand.keypoints),
        chain=jnp.asarray(chain), q_lower=jnp.asarray(hand.q_lower),
        q_upper=jnp.asarray(hand.q_upper),
        weights=jnp.asarray(contact_weights(hands.contact_prior(hand), k, cfg.alpha)))
    sample = functools.partial(_sample_pairs, hand=hand, batch_size=batch_size or cfg.batch_size,
                               pair_max_angle=cfg.pair_max_angle)
    return HandSampler(name=hand.name, arrays=arrays, sample=sample)


@functools.partial(jax.jit, static_argnames=("hand", "batch_size", "pair_max_angle"))
def _sample_pairs(key: jax.Array, arr: HandArrays, *, hand, batch_size: int,
                  pair_max_angle: float = 0.0) -> PairBatch:
    """B pairs (q1, q2) ~ sample_q of ``hand`` -> PairBatch. Module-level jit, so every
    make_sampler of the same (hand, B) reuses one compiled program."""
    palm = _palm_body(hand)
    n_wrist = hand.nq - hand.n_joints

    def one(q):
        xpos, xmat = kinematics.fk(arr.model, q)
        p = kinematics.world_points(xpos, xmat, arr.keypoints.body, arr.keypoints.local)
        code = chain_code(q, arr.chain, arr.q_lower, arr.q_upper)
        return p, code, PalmFrame(rot=xmat[palm], pos=xpos[palm])

    q = kinematics.sample_q(key, hand, (2, batch_size))                     # [2, B, Q]
    if pair_max_angle > 0:
        # The wrist hinges are intrinsic XYZ Euler angles (hands.mjcf): turn q1's orientation by a
        # random rotation of angle <= pair_max_angle and write it back as q2's wrist angles.
        k_axis, k_angle = jax.random.split(jax.random.fold_in(key, 1))
        axis = jax.random.normal(k_axis, (batch_size, 3))
        axis = axis / jnp.linalg.norm(axis, axis=-1, keepdims=True)
        angle = jax.random.uniform(k_angle, (batch_size, 1), maxval=pair_max_angle)
        r1 = Rotation.from_euler("XYZ", q[0, :, n_wrist - 3:n_wrist])
        r2 = Rotation.from_rotvec(axis * angle) * r1
        q = q.at[1, :, n_wrist - 3:n_wrist].set(r2.as_euler("XYZ"))
    p, code, frame = jax.vmap(jax.vmap(one))(q)
    return PairBatch(p1=p[0], p2=p[1], code1=code[0], code2=code[1],
                     palm1=jax.tree_util.tree_map(lambda x: x[0], frame),
                     palm2=jax.tree_util.tree_map(lambda x: x[1], frame),
                     weights=arr.weights)
