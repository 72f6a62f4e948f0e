"""Grasps of mixed quality for testing the simulation test (not the project's grasp generator).

A pre-grasp puts a random palm keypoint (root-body keypoint) at ``gap`` metres off a random
object surface point, its normal facing the object, random spin about it, hand joints at the
canonical pose. The fingers are then closed onto a (temporarily very heavy, hence fixed)
object with MuJoCo C, and the joint angles where they stop are the grasp. Perturbed copies
(wrist shift/rotation, joint noise) give marginal and bad grasps. Host side (MuJoCo C).

    python -m experiments.sim_grasps --hand barrett --object contactdb+cube_medium --n 64 --out g.npz
"""
from __future__ import annotations

import dataclasses
import warnings

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from mango_jax import hands, objects
from mango_jax.sim.config import SimConfig
from mango_jax.sim.controller import closing_directions
from mango_jax.sim.scene import make_scene


def _align(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation matrix taking unit vector a to unit vector b."""
    v, c = np.cross(a, b), float(a @ b)
    if c < -1 + 1e-8:
        p = np.eye(3)[np.argmin(np.abs(a))]
        axis = np.cross(a, p)
        return Rotation.from_rotvec(np.pi * axis / np.linalg.norm(axis)).as_matrix()
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1 + c)


def pregrasps(hand, obj, n: int, rng: np.random.Generator, gap=(0.005, 0.02)) -> np.ndarray:
    """n pre-grasp poses q [n, Q] (joints canonical) that do not touch the object."""
    scene = make_scene(hand, obj)
    m, d = scene.mj_model, mujoco.MjData(scene.mj_model)
    keep = []
    while len(keep) < n:
        for q in _pregrasps(hand, obj, 4 * n, rng, gap):
            mujoco.mj_resetData(m, d)
            d.qpos[:hand.nq] = q
            mujoco.mj_kinematics(m, d)
            mujoco.mj_collision(m, d)
            if d.ncon == 0:
                keep.append(q)
    return np.stack(keep[:n])


def _pregrasps(hand, obj, n, rng, gap):
    pts, nrm = objects.surface_samples(obj, 4 * n, seed=int(rng.integers(1 << 30)))
    kp = hand.keypoints
    # "Palm": keypoints of the body nearest the root that has any (the root may have none).
    body = np.asarray(kp.body)
    palm = np.flatnonzero(body == body.min())
    q0 = hands.canonical_qpos(hand.mj_model)
    # Keypoints live in their body's frame; the wrist joints move the root. Take the palm body's
    # pose in the root frame at the canonical pose (identity for hands whose root is the palm).
    d = mujoco.MjData(hand.mj_model)
    d.qpos[:] = q0
    mujoco.mj_kinematics(hand.mj_model, d)
    rb, tb = d.xmat[body.min()].reshape(3, 3).copy(), d.xpos[body.min()].copy()
    out = np.tile(q0, (n, 1))
    for i in range(n):
        j = rng.integers(len(pts))
        p, nn = pts[j].astype(float), nrm[j].astype(float)
        k = palm[rng.integers(len(palm))]
        l, nl = rb @ np.asarray(kp.local[k], float) + tb, rb @ np.asarray(kp.normal[k], float)
        r = _align(nl / np.linalg.norm(nl), -nn)
        r = Rotation.from_rotvec(nn * rng.uniform(-np.pi, np.pi)).as_matrix() @ r
        t = p + rng.uniform(*gap) * nn - r @ l
        out[i, :3] = t
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")   # gimbal lock: any of the equivalent angles will do
            out[i, 3:6] = Rotation.from_matrix(r).as_euler("XYZ")
    return out.astype(np.float32)


def squeeze(hand, obj, q_pre: np.ndarray, cfg: SimConfig = SimConfig(),
            seconds: float = 2.0, torque: float = 0.5):
    """Close the fingers from q_pre [n, Q] onto a fixed object with a gentle torque.
    Returns (grasps q [n, Q], number of hand bodies touching the object [n])."""
    heavy = dataclasses.replace(cfg, density=1e7, joint_force_limit=torque)
    scene = make_scene(hand, obj, heavy)
    m, d = scene.mj_model, mujoco.MjData(scene.mj_model)
    dirs = closing_directions(scene, None, q_pre)
    lo, hi = hand.q_lower[6:], hand.q_upper[6:]
    out = q_pre.copy()
    nb = np.zeros(len(q_pre), int)
    for i, q in enumerate(q_pre):
        target = q.astype(np.float64).copy()
        target[6:] = np.where(dirs[i] > 0, hi, lo)
        mujoco.mj_resetData(m, d)
        d.qpos[:hand.nq] = q
        d.ctrl[:] = target[scene.act_qadr]
        for _ in range(int(seconds / cfg.timestep)):
            mujoco.mj_step(m, d)
        out[i, 6:] = np.clip(d.qpos[6:hand.nq], lo, hi)
        nb[i] = len({int(m.geom_bodyid[g]) for g in d.contact.geom[:d.ncon].ravel()} - {scene.obj_body})
    return out, nb


def mixed_grasps(hand, obj, n: int, seed: int = 0, cfg: SimConfig = SimConfig(),
                 min_bodies: int = 3):
    """n grasps [n, Q] and a tag per grasp: 0 squeezed (>= min_bodies touching), 1 mildly
    perturbed, 2 strongly perturbed copies of those; 3 squeezed with fewer bodies touching."""
    hand = hands.load_hand(hand) if isinstance(hand, str) else hand
    obj = objects.load_object(obj) if isinstance(obj, str) else obj
    rng = np.random.default_rng(seed)
    cand, nb = squeeze(hand, obj, pregrasps(hand, obj, 4 * n, rng), cfg)
    good, weak = cand[nb >= min_bodies], cand[nb < min_bodies]
    tag = rng.integers(0, 4, n) if len(good) else np.full(n, 3)
    q = np.where((tag == 3)[:, None], weak[rng.integers(len(weak), size=n)] if len(weak) else cand[:n],
                 good[rng.integers(len(good), size=n)] if len(good) else cand[:n])
    tag3 = tag == 3
    tag = np.where(tag3, 0, tag)
    scale = np.array([0.0, 1.0, 3.0])[tag][:, None]
    rngj = hand.q_upper[6:] - hand.q_lower[6:]
    q[:, :3] += scale * rng.normal(0, 0.004, (n, 3))
    q[:, 3:6] += scale * rng.normal(0, 0.04, (n, 3))
    q[:, 6:] += scale * rng.normal(0, 0.03, (n, hand.n_joints)) * rngj
    q[:, 6:] = np.clip(q[:, 6:], hand.q_lower[6:], hand.q_upper[6:])
    return q.astype(np.float32), np.where(tag3, 3, tag)
