"""C path of the simulation test: ``mujoco.rollout`` on CPU threads, the reference backend."""
from __future__ import annotations

import os

import mujoco
import numpy as np

from mango_jax.sim.config import CONTROL_SPEC, PUSH_DIRS, STATE_SPEC
from mango_jax.sim.controller import ramp
from mango_jax.sim.scene import Scene


def run(scene: Scene, qpos0, ctrl, qpen, nthread: int | None = None, trajectory=False):
    """MuJoCo C reference via mujoco.rollout: qpos0 [B, nq], ctrl [B, nu], qpen [B, nq] -> dict
    com [B, 7, 3], bad [B], ncon [B], pen [B] (as :func:`mango_jax.sim.mjx_batch.run`); with
    trajectory=True also returns the per-step qpos [B, T, nq]."""
    from mujoco import rollout

    cfg, m = scene.cfg, scene.mj_model
    nthread = nthread or os.cpu_count() or 1
    datas = [mujoco.MjData(m) for _ in range(nthread)]
    d = datas[0]
    ob = scene.obj_body
    B = len(qpos0)
    nstate = mujoco.mj_stateSize(m, STATE_SPEC)
    states = np.empty((B, nstate))
    pen = np.zeros(B)
    for i in range(B):
        mujoco.mj_resetData(m, d)
        d.qpos[:] = qpen[i]
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        if d.ncon:
            pen[i] = max(0.0, -d.contact.dist[:d.ncon].min())
        mujoco.mj_resetData(m, d)
        d.qpos[:] = qpos0[i]
        mujoco.mj_getState(m, d, states[i], STATE_SPEC)
    # Controls per step: servo targets, and the push as xfrc_applied on the object body.
    T = cfg.total_steps
    nu, nb = m.nu, m.nbody
    phase_of_step = np.concatenate([np.zeros(cfg.close_steps, int)] +
                                   [np.full(cfg.push_steps, k + 1) for k in range(6)])
    forces = np.concatenate([np.zeros((1, 3)), PUSH_DIRS * cfg.push_scale * scene.obj_mass * 9.81])
    xfrc = np.zeros((T, nb, 6))
    xfrc[:, ob, :3] = forces[phase_of_step]
    xfrc = xfrc.reshape(T, nb * 6)
    # Time of each state (to detect MuJoCo's silent reset of a diverged state).
    t_expect = cfg.timestep * np.arange(1, T + 1)
    iq, iv = 1, 1 + m.nq
    ends = np.concatenate([[cfg.close_steps - 1], cfg.close_steps - 1 + cfg.push_steps * np.arange(1, 7)])
    com = np.zeros((B, 7, 3))
    bad = np.zeros(B, bool)
    ncon = np.zeros(B, np.int64)
    traj = np.zeros((B, T, m.nq)) if trajectory else None
    with rollout.Rollout(nthread=nthread if nthread > 1 else 0) as pool:
        for s in range(0, B, cfg.c_chunk):
            sl = slice(s, min(B, s + cfg.c_chunk))
            n = sl.stop - sl.start
            control = np.empty((n, T, nu + nb * 6))
            control[:, :, :nu] = ctrl[sl, None, :]
            if cfg.ramp_time > 0:
                u0 = qpos0[sl][:, scene.act_qadr]
                a = ramp(cfg, np.arange(cfg.close_steps, dtype=float))[None, :, None]
                control[:, :cfg.close_steps, :nu] = u0[:, None] + a * (ctrl[sl] - u0)[:, None]
            control[:, :, nu:] = xfrc[None]
            st, _ = pool.rollout(m, datas, states[sl], control, control_spec=CONTROL_SPEC)
            time_ok = np.all(np.abs(st[:, :, 0] - t_expect[None]) < 0.5 * cfg.timestep, 1)
            finite = np.all(np.isfinite(st), (1, 2))
            fast = np.max(np.abs(np.nan_to_num(st[:, :, iv:iv + m.nv], nan=np.inf)), (1, 2)) > cfg.diverge_speed
            bad[sl] = ~time_ok | ~finite | fast
            if trajectory:
                traj[sl] = st[:, :, iq:iq + m.nq]
            for k in range(n):
                for p, e in enumerate(ends):
                    d.qpos[:] = st[k, e, iq:iq + m.nq]
                    mujoco.mj_kinematics(m, d)
                    com[s + k, p] = d.xipos[ob]
                mujoco.mj_setState(m, d, st[k, -1], STATE_SPEC)
                d.ctrl[:] = ctrl[s + k]
                mujoco.mj_forward(m, d)
                ncon[s + k] = int(np.sum(d.contact.dist[:d.ncon] <= 0.0))
    out = dict(com=com, bad=bad, ncon=ncon, pen=pen)
    if trajectory:
        out["traj"] = traj
    return out
