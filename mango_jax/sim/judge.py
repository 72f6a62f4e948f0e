"""The simulation test's entry point: :func:`evaluate` on a batch of grasps (host side; the MJX
backend runs one compiled rollout per hand, :mod:`.mjx_batch`; the C one ``mujoco.rollout``)."""
from __future__ import annotations

import numpy as np

from mango_jax.sim import c_batch
from mango_jax.sim.config import SimConfig, SimResult
from mango_jax.sim.controller import check_inputs, closing_directions_np, initial_state
from mango_jax.sim.scene import Scene, make_scene


def default_backend() -> str:
    """'mjx' when JAX has an accelerator, else 'c' (MuJoCo C on CPU threads is faster there)."""
    import jax
    return "mjx" if jax.default_backend() in ("gpu", "cuda", "rocm", "tpu") else "c"


def _result(raw: dict, dirs, cfg: SimConfig, backend: str) -> SimResult:
    com = raw["com"]
    disp = np.linalg.norm(com[:, -1] - com[:, 0], axis=-1)
    bad = raw["bad"] | ~np.all(np.isfinite(com), (1, 2))
    disp = np.where(np.isfinite(disp), disp, np.inf)
    ncon = np.where(bad, 0, raw["ncon"]).astype(np.int32)
    success = (disp < cfg.success_dist) & (ncon > 0) & ~bad
    return SimResult(success=success, displacement=disp.astype(np.float32), contact_count=ncon,
                     penetration=np.asarray(raw["pen"], np.float32), diverged=bad,
                     directions=np.asarray(dirs, np.int8), backend=backend)


def _directions(scene: Scene, q: np.ndarray, directions) -> np.ndarray:
    """The protocol's closing directions [B, J], or a checked override."""
    if directions is None:
        return closing_directions_np(scene, q)
    dirs = np.asarray(directions, np.float32)
    if dirs.shape != (len(q), scene.hand.n_joints):
        raise ValueError(f"directions must have shape [B, J] = {(len(q), scene.hand.n_joints)}, "
                         f"got {dirs.shape}")
    return dirs


def evaluate(hand, obj, q, cfg: SimConfig = SimConfig(), backend: str = "auto",
             nthread: int | None = None, directions: np.ndarray | None = None) -> SimResult:
    """Run the simulation test on a batch of grasps.

    hand: Hand, hand name, or a Scene (then obj and cfg are taken from it; pass obj=None).
    q [B, Q] grasps (host or device array). The test is deterministic (no randomness), so equal
    inputs give equal labels.
    backend: 'mjx', 'c' or 'auto' (see default_backend). nthread: C threads (default all cores).
    directions [B, J]: closing direction per joint in {-1, 0, +1} instead of the protocol's
    geometric rule (diagnostics only; 0 holds the joint at q).
    """
    scene = hand if isinstance(hand, Scene) else make_scene(hand, obj, cfg)
    q = check_inputs(scene, q)
    if backend == "auto":
        backend = default_backend()
    if backend not in ("mjx", "c"):
        raise ValueError(f"backend={backend!r}; valid: 'auto', 'mjx', 'c'")
    dirs = _directions(scene, q, directions)
    qpos0, ctrl = initial_state(scene, q, dirs)
    qpen = qpos0.copy()
    qpen[:, :q.shape[1]] = q
    if backend == "mjx":
        from mango_jax.sim import mjx_batch    # imports MJX and JAX only when used
        raw = mjx_batch.run(scene, qpos0, ctrl, qpen)
    else:
        raw = c_batch.run(scene, qpos0, ctrl, qpen, nthread)
    return _result(raw, dirs, scene.cfg, backend)


def mjx_compile_count() -> int:
    """Compilations the MJX rollout holds in this process (one per hand x config x chunk size,
    shared by every object of the padded shape)."""
    from mango_jax.sim import mjx_batch
    return mjx_batch.compile_count()


def rollout_trajectory(scene: Scene, q: np.ndarray) -> np.ndarray:
    """qpos per step [T, nq] of one grasp q [Q] on the C path (for rendering)."""
    q = check_inputs(scene, np.asarray(q)[None])
    dirs = closing_directions_np(scene, q)
    qpos0, ctrl = initial_state(scene, q, dirs)
    qpen = qpos0.copy()
    qpen[:, :q.shape[1]] = q
    return c_batch.run(scene, qpos0, ctrl, qpen, nthread=1, trajectory=True)["traj"][0]
