"""The protocol's controller (host side): closing direction of every hand joint from the
geometry, the start pose and servo targets, and the checked input batch."""
from __future__ import annotations

import mujoco
import numpy as np

from mango_jax import hands as hands_lib
from mango_jax.sim.config import SimConfig
from mango_jax.sim.scene import Scene, make_scene


def closing_directions_np(scene: Scene, q: np.ndarray) -> np.ndarray:
    """q [B, Q] -> [B, J] float32 in {-1, +1} (see closing_directions). Host side, MuJoCo C
    kinematics: a few microseconds per grasp, no compilation."""
    hand, m = scene.hand, scene.mj_model
    d = mujoco.MjData(m)
    kp = hand.keypoints
    kp_body, kp_local = np.asarray(kp.body), np.asarray(kp.local, np.float64)
    jids = np.array([m.joint(n).id for n in hand.joint_names[6:]])
    slide = m.jnt_type[jids] == mujoco.mjtJoint.mjJNT_SLIDE
    # Points moved by joint j: keypoints on its subtree's bodies, plus those bodies' COMs.
    w_com = scene.subtree.astype(np.float64)
    w_com[:, scene.obj_body] = 0.0
    w = np.concatenate([scene.subtree[:, kp_body].astype(np.float64), w_com], 1)   # [J, P]
    surf = scene.surface.astype(np.float64)
    out = np.empty((len(q), len(jids)), np.float32)
    for i, qi in enumerate(q):
        d.qpos[:hand.nq] = qi
        mujoco.mj_kinematics(m, d)
        pts = np.concatenate([d.xpos[kp_body] + np.einsum("kij,kj->ki",
                                                          d.xmat[kp_body].reshape(-1, 3, 3), kp_local),
                              d.xipos])                                             # [P, 3]
        d2 = (pts ** 2).sum(1)[:, None] - 2 * pts @ surf.T + (surf ** 2).sum(1)[None]
        toward = surf[np.argmin(d2, 1)] - pts
        toward /= np.linalg.norm(toward, axis=-1, keepdims=True) + 1e-9
        axis, anchor = d.xaxis[jids], d.xanchor[jids]                              # [J, 3]
        vel = np.where(slide[:, None, None], axis[:, None, :],
                       np.cross(axis[:, None, :], pts[None] - anchor[:, None, :]))  # [J, P, 3]
        score = np.sum(w * np.einsum("jpc,pc->jp", vel, toward), 1)
        out[i] = np.where(score >= 0, 1.0, -1.0)
    for idx, leader, mult, _ in hand.mimic:   # a follower closes with its leader
        out[:, idx - 6] = out[:, leader - 6] * (np.sign(mult) or 1.0)
    return out


def closing_directions(scene_or_hand, obj, q, cfg: SimConfig = SimConfig()) -> np.ndarray:
    """Which way closes each hand joint: +1 if increasing the joint moves the bodies it carries
    towards the object's nearest surface points (summed over the keypoints and body centres of
    its subtree, at the grasp pose), else -1. q [B, Q] -> [B, J] float32."""
    scene = (scene_or_hand if isinstance(scene_or_hand, Scene)
             else make_scene(scene_or_hand, obj, cfg))
    q = hands_lib.check_q(scene.hand, q)
    return closing_directions_np(scene, q.reshape(-1, q.shape[-1])).reshape(*q.shape[:-1], -1)


def initial_state(scene: Scene, q: np.ndarray, dirs: np.ndarray):
    """Start pose and servo targets. q [B, Q], dirs [B, J] -> (qpos0 [B, nq], ctrl [B, nu])."""
    cfg, hand = scene.cfg, scene.hand
    lo = hand.q_lower[6:].astype(np.float64)
    hi = hand.q_upper[6:].astype(np.float64)
    rng = hi - lo
    j = q[:, 6:].astype(np.float64)
    outer = np.clip(j - dirs * cfg.outer_frac * rng, lo, hi)
    inner = np.clip(j + dirs * cfg.inner_frac * rng, lo, hi)
    start = np.concatenate([q[:, :6], outer], 1)
    target = np.concatenate([q[:, :6], inner], 1)
    for idx, leader, mult, off in hand.mimic:
        start[:, idx] = mult * start[:, leader] + off
        target[:, idx] = mult * target[:, leader] + off
    B = len(q)
    qpos0 = np.concatenate([start, np.tile([0, 0, 0, 1, 0, 0, 0.0], (B, 1))], 1)
    return qpos0, target[:, scene.act_qadr]


def grasp_states(scene: Scene, q: np.ndarray, dirs: np.ndarray):
    """:func:`initial_state` plus the grasp pose itself (the hand at q, the object at rest), where
    the penetration is measured. q [B, Q], dirs [B, J] -> (qpos0, ctrl, qpen [B, nq])."""
    qpos0, ctrl = initial_state(scene, q, dirs)
    qpen = qpos0.copy()
    qpen[:, :q.shape[1]] = q
    return qpos0, ctrl, qpen


def ramp(cfg: SimConfig, step, xp=np):
    """Fraction of the way from the start targets to q_inner after closing step ``step``
    (numpy or jax.numpy as ``xp``)."""
    return xp.minimum(1.0, (step + 1) * cfg.timestep / cfg.ramp_time)


def check_inputs(scene: Scene, q) -> np.ndarray:
    q = np.asarray(q)
    if q.ndim != 2:
        raise ValueError(f"q must have shape [B, {scene.hand.nq}] (a batch of grasps), got {q.shape}")
    if len(q) == 0:
        raise ValueError("q is empty; pass at least one grasp")
    return hands_lib.check_q(scene.hand, q)
