"""Forward kinematics from MJX and hand keypoints P_e(q), jit and vmap friendly.

All functions take one configuration; ``jax.vmap`` adds the batch (``in_axes=(None, None, 0)``).
Frames: world = the object frame; ``q`` is the hand model's qpos (see :mod:`mango_jax.hands`).
"""
from __future__ import annotations

import contextlib
import io

import jax
import jax.numpy as jnp
from flax import struct

from mango_jax.rotations import PRECISION   # full float32 geometry (why: there)

# mjx prints a notice on stdout when its optional Warp backend is absent; keep stdout clean.
with contextlib.redirect_stdout(io.StringIO()):
    from mujoco import mjx



@struct.dataclass
class Keypoints:
    """Hand surface keypoints, tied to bodies. local [K,3] and normal [K,3] in body frames,
    body [K] int32 MuJoCo body ids."""
    local: jax.Array
    normal: jax.Array
    body: jax.Array


def fk(model: mjx.Model, q: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Body poses. q [Q] -> (xpos [nbody,3], xmat [nbody,3,3]) in the world (object) frame."""
    data = mjx.make_data(model).replace(qpos=jnp.asarray(q, jnp.float32))
    with jax.default_matmul_precision(PRECISION):    # MJX's own products, at trace time
        data = mjx.kinematics(model, data)
    return data.xpos, data.xmat


def world_points(xpos: jax.Array, xmat: jax.Array, body: jax.Array, local: jax.Array) -> jax.Array:
    """Points fixed to bodies, in the world frame: xpos [nbody,3], xmat [nbody,3,3], body [K],
    local [K,3] (body frames) -> [K,3]."""
    return xpos[body] + jnp.einsum("kij,kj->ki", xmat[body], local, precision=PRECISION)


def keypoints_world(model: mjx.Model, kp: Keypoints, q: jax.Array) -> jax.Array:
    """P_e(q): keypoint positions. q [Q] -> [K,3] metres, world frame."""
    xpos, xmat = fk(model, q)
    return world_points(xpos, xmat, kp.body, kp.local)


def apply_mimic(hand, q: jax.Array) -> jax.Array:
    """Set mimic joints from their leaders: q [..., Q] -> [..., Q] (no-op without mimic joints)."""
    for idx, leader, mult, off in hand.mimic:
        q = q.at[..., idx].set(mult * q[..., leader] + off)
    return q


def sample_q(key: jax.Array, hand, shape: tuple[int, ...] = ()) -> jax.Array:
    """Uniform q in the hand's feasible set: the wrist within its sampling bounds, every joint
    within its own limits, mimic followers included (a leader is drawn from the range
    :func:`mango_jax.hands.handmodel.feasible_bounds` leaves it, then its followers are set).
    ``hand``: a Hand or a HandModel. Returns [*shape, Q] float32.
    """
    from mango_jax.hands import handmodel   # imports this module
    lo, hi = handmodel.feasible_bounds(hand)
    lo = jnp.maximum(jnp.asarray(hand.q_lower, jnp.float32), lo)
    hi = jnp.minimum(jnp.asarray(hand.q_upper, jnp.float32), hi)
    q = jax.random.uniform(key, (*shape, hand.nq), minval=lo, maxval=hi)
    return handmodel.project_q(hand, q, (lo, hi))   # sets followers (chains too)
