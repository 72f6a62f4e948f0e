"""HandModel: the device-side arrays of one hand, a pytree passed into jitted functions.

Built once per hand (host side, :func:`hand_model`) from a converted :class:`mango_jax.hands.Hand`.
The field model's data, the realisation optimiser and its initialisation all take it as an
argument, so one compilation serves every object; only the static fields (name, mimic map) and
the MJX model's shapes differ between hands. The palm frame and the canonical open pose come from
:func:`mango_jax.optim.synth.hand_geometry` and :func:`mango_jax.optim.synth.reference_poses`
(one definition each).
"""
from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from mango_jax.fields import PrimitiveSet
from mango_jax.hands import kinematics
from mango_jax.hands import load as hands
from mango_jax.nets.robot_encoder import contact_weights
from mango_jax.rotations import axis_angle, euler_xyz, rotation_between, skew


@struct.dataclass
class HandModel:
    """One hand on the device.

    model: mjx.Model; keypoints: Keypoints (N entries); q_lower, q_upper [Q] sampling bounds
    (wrist translation +-bound, rotations +-pi, joints at their limits); q_open [Q] the open pose
    (wrist at identity, joints at 0 clipped into their limits); palm_point [3] and approach [3]
    (unit) in the root body frame; weights [N] contact weights w_i^e (mean 1; ones without a
    contact prior); link_dist [N, N] int32 kinematic-tree distance between the keypoints' links.
    Static: name, mimic ((qpos index, leader index, mult, offset), ...).
    """
    model: object
    keypoints: kinematics.Keypoints
    q_lower: jax.Array
    q_upper: jax.Array
    q_open: jax.Array
    palm_point: jax.Array
    approach: jax.Array
    weights: jax.Array
    link_dist: jax.Array
    name: str = struct.field(pytree_node=False, default="")
    mimic: tuple = struct.field(pytree_node=False, default=())

    @property
    def nq(self) -> int:
        return self.q_lower.shape[-1]

    @property
    def n_keypoints(self) -> int:
        return self.keypoints.body.shape[-1]


def hand_model(hand: hands.Hand | str, alpha: float = 0.1, uniform_weights: bool = False) -> HandModel:
    """Build the HandModel of a converted hand (a Hand or a name/folder for hands.load_hand).

    Contact weights follow the paper's w_i^e = (c_i + alpha) / mean(c + alpha) from the hand's
    contact prior; ``uniform_weights`` (or a hand without a prior, e.g. an unseen one) gives ones.
    """
    from mango_jax.optim.synth import hand_geometry, reference_poses

    if isinstance(hand, str):
        hand = hands.load_hand(hand)
    hg = hand_geometry(hand)
    q_open, _ = reference_poses(hand)
    kp_body = np.asarray(hand.keypoints.body)
    n = len(kp_body)
    prior = None if uniform_weights else hands.contact_prior(hand)
    f32 = lambda a: jnp.asarray(a, jnp.float32)
    return HandModel(model=hand.mjx_model,
                     keypoints=jax.tree_util.tree_map(jnp.asarray, hand.keypoints),
                     q_lower=f32(hand.q_lower), q_upper=f32(hand.q_upper), q_open=f32(q_open),
                     palm_point=hg.palm_point, approach=hg.approach,
                     weights=f32(contact_weights(prior, n, alpha)),
                     link_dist=jnp.asarray(np.asarray(hand.body_graph)[kp_body][:, kp_body], jnp.int32),
                     name=hand.name, mimic=tuple(hand.mimic))


def keypoints(hm: HandModel, q: jax.Array) -> jax.Array:
    """P_e(q): q [Q] -> keypoints [N, 3] (m, object frame). vmap for a batch."""
    return kinematics.keypoints_world(hm.model, hm.keypoints, q)


def clip_q(hm: HandModel, q: jax.Array) -> jax.Array:
    """q [..., Q] with the hand joints clipped into their limits and mimic joints set from their
    leaders (the wrist is left free)."""
    j = jnp.clip(q[..., 6:], hm.q_lower[6:], hm.q_upper[6:])
    return kinematics.apply_mimic(hm, jnp.concatenate([q[..., :6], j], axis=-1))


@dataclasses.dataclass(frozen=True)
class InitConfig:
    """The object-conditioned pre-grasp q0 (paper Sec. III-F): a primitive is drawn, the palm
    point is placed ``offset`` (m, uniform in the range) along its outward normal, the approach
    axis points back along the normal, the roll about it is uniform, the fingers are open."""
    offset: tuple[float, float] = (0.03, 0.06)


def initial_q(key: jax.Array, hm: HandModel, prims: PrimitiveSet,
              cfg: InitConfig = InitConfig(), near: jax.Array | None = None) -> jax.Array:
    """One pre-grasp q0 [Q] for the object of ``prims`` (shared by training data and realisation).

    Without ``near``: the primitive and the roll are uniform (the realisation's start). With a
    grasp ``near`` [Q]: the primitive is the one facing that grasp's palm (normal against its
    approach axis) nearest to its palm point, and the roll the one closest to its orientation, so
    a training sample's q0 is the start from which that grasp is the one to realise; the offset
    stays random. Fingers open in both cases.
    """
    kj, kroll, kdist = jax.random.split(key, 3)
    if near is None:
        j = jax.random.randint(kj, (), 0, prims.mu.shape[0])
    else:
        xpos, xmat = kinematics.fk(hm.model, near)
        palm = xpos[1] + xmat[1] @ hm.palm_point
        appr = xmat[1] @ hm.approach
        facing = prims.normal @ appr < 0
        dist = jnp.linalg.norm(prims.mu - palm, axis=-1)
        j = jnp.argmin(jnp.where(facing, dist, dist + 1e3))
    n = prims.normal[j] / jnp.linalg.norm(prims.normal[j])
    r0 = rotation_between(hm.approach, -n)
    if near is None:
        roll = jax.random.uniform(kroll, (), maxval=2 * jnp.pi)
    else:
        # max over theta of tr(R*^T R_n(theta) R0) = c0 + s sin(theta) - c cos(theta).
        k = skew(n)
        a = r0 @ xmat[1].T
        roll = jnp.arctan2(jnp.trace(a @ k), -jnp.trace(a @ k @ k))
    r = axis_angle(n * roll) @ r0
    d = jax.random.uniform(kdist, (), minval=cfg.offset[0], maxval=cfg.offset[1])
    t = prims.mu[j] + d * n - r @ hm.palm_point
    q = jnp.concatenate([t, euler_xyz(r), hm.q_open[6:]])
    return kinematics.apply_mimic(hm, q)


def _mimic_roots(mimic: tuple) -> dict:
    """Follower qpos index -> (root leader index, mult, off) with q_f = mult * q_root + off,
    following chains of mimic joints (a leader that is itself a follower)."""
    lead = {int(i): (int(l), float(m), float(o)) for i, l, m, o in mimic}
    out = {}
    for f in lead:
        a, b, i, seen = 1.0, 0.0, f, {f}
        while i in lead:
            l, m, o = lead[i]
            a, b = a * m, a * o + b
            if l in seen:
                raise ValueError(f"mimic joints form a cycle through qpos index {l}")
            seen.add(l)
            i = l
        out[f] = (i, a, b)
    return out


def feasible_bounds(hm: HandModel) -> tuple[jax.Array, jax.Array]:
    """Bounds of the feasible set of q: (lo [Q], hi [Q]).

    ``hm``: a HandModel or a Hand (q_lower, q_upper, mimic, name). Wrist entries (0:6) are
    unbounded (-inf, +inf). A hand joint's entry is its own limits; a
    mimic leader's entry is additionally intersected with the preimage of every follower's limits
    under q_f = mult * q_leader + off (chains of mimic joints composed), so that clipping q into
    [lo, hi] and then setting the followers from their leaders (kinematics.apply_mimic) keeps
    every joint, followers included, inside its own limits. Works on concrete and on traced
    HandModels (mimic is static); on concrete ones an empty interval raises ValueError.
    """
    lo = jnp.concatenate([jnp.full((6,), -jnp.inf, jnp.float32), hm.q_lower[6:]])
    hi = jnp.concatenate([jnp.full((6,), jnp.inf, jnp.float32), hm.q_upper[6:]])
    for f, (r, a, b) in _mimic_roots(hm.mimic).items():
        lf, hf = hm.q_lower[f], hm.q_upper[f]
        if a == 0.0:   # constant follower: no constraint on the leader, or none feasible
            ok = (lf <= b) & (b <= hf)
            lo = lo.at[r].set(jnp.where(ok, lo[r], jnp.inf))
            hi = hi.at[r].set(jnp.where(ok, hi[r], -jnp.inf))
            continue
        p, s = (lf - b) / a, (hf - b) / a
        lo = lo.at[r].max(jnp.minimum(p, s))
        hi = hi.at[r].min(jnp.maximum(p, s))
    if not isinstance(lo, jax.core.Tracer) and not isinstance(hi, jax.core.Tracer):
        bad = np.flatnonzero(np.asarray(lo) > np.asarray(hi))
        if bad.size:
            raise ValueError(f"hand {hm.name!r}: no joint value of qpos indices {bad.tolist()} keeps "
                             "their mimic followers inside the followers' limits")
    return lo, hi


def project_q(hm: HandModel, q: jax.Array, bounds: tuple[jax.Array, jax.Array] | None = None
              ) -> jax.Array:
    """q [..., Q] -> the nearest-by-clipping feasible q: every coordinate clipped into
    ``feasible_bounds(hm)`` (or the given (lo, hi)), then mimic followers set from their leaders."""
    lo, hi = feasible_bounds(hm) if bounds is None else bounds
    q = jnp.clip(q, lo, hi)
    # A follower of a follower needs its leader set first: one pass per link of the longest chain.
    lead = {int(i): int(l) for i, l, *_ in hm.mimic}
    depth = 0
    for f in lead:
        d, i = 0, f
        while i in lead and d <= len(lead):
            d, i = d + 1, lead[i]
        depth = max(depth, d)
    for _ in range(depth):
        q = kinematics.apply_mimic(hm, q)
    return q
