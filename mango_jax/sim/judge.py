"""The simulation test's entry point: :func:`evaluate` on a batch of grasps (host side; the MJX
backend runs one compiled rollout per hand, :mod:`.mjx_batch`; the C one ``mujoco.rollout``)."""
from __future__ import annotations

import numpy as np

from mango_jax.sim import c_batch
from mango_jax.sim.config import PUSH_DIRS, SimConfig, SimResult
from mango_jax.sim.controller import check_inputs, closing_directions_np, grasp_states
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
                     directions=np.asarray(dirs, np.int8), backend=backend, com=np.asarray(com))


def empty_result(n_joints: int, cfg: SimConfig, backend: str) -> SimResult:
    """A SimResult of zero grasps, with the dtypes and shapes :func:`_result` gives any batch."""
    raw = {"com": np.zeros((0, len(PUSH_DIRS) + 1, 3)), "bad": np.zeros(0, bool), "ncon": np.zeros(0), "pen": np.zeros(0)}
    return _result(raw, np.zeros((0, n_joints)), cfg, backend)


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
    return evaluate_many([scene], [q], backend, nthread, None if directions is None else [directions])[0]


def resolve_backend(backend: str) -> str:
    """'auto' -> default_backend(); 'mjx' and 'c' as given; anything else is an error."""
    if backend == "auto":
        backend = default_backend()
    if backend not in ("mjx", "c"):
        raise ValueError(f"backend={backend!r}; valid: 'auto', 'mjx', 'c'")
    return backend


def evaluate_many(scenes, qs, backend: str = "auto", nthread: int | None = None,
                  directions=None) -> list[SimResult]:
    """:func:`evaluate` on several scenes (Scene objects, e.g. one hand on many objects), one
    SimResult per scene; qs: one q [B_k, Q] per scene. On MJX the scenes of one hand and padded
    shape share batches (``mjx_batch.run_many``), so objects with few grasps each still fill a
    GPU batch; labels equal :func:`evaluate`'s scene by scene. directions: None or one [B_k, J]
    per scene."""
    backend = resolve_backend(backend)
    if len(qs) != len(scenes) or (directions is not None and len(directions) != len(scenes)):
        raise ValueError(f"evaluate_many: {len(scenes)} scenes need as many q batches (got {len(qs)})"
                         + ("" if directions is None else f" and directions (got {len(directions)})"))
    if backend == "mjx" and len(scenes) > 1:
        from mango_jax.sim import mjx_batch
        mjx_batch.check_batchable(scenes)      # before any work
    states = []
    for k, scene in enumerate(scenes):
        q = check_inputs(scene, qs[k])
        dirs = _directions(scene, q, None if directions is None else directions[k])
        states.append((dirs, *grasp_states(scene, q, dirs)))
    if backend == "mjx":
        from mango_jax.sim import mjx_batch    # imports MJX and JAX only when used
        raws = mjx_batch.run_many(scenes, *zip(*[s[1:] for s in states])) if scenes else []
    else:
        raws = [c_batch.run(sc, st[1], st[2], st[3], nthread) for sc, st in zip(scenes, states)]
    return [_result(raw, st[0], sc.cfg, backend) for raw, st, sc in zip(raws, states, scenes)]


def mjx_compile_count() -> int:
    """Compilations the MJX rollout holds in this process (one per hand x config x chunk size,
    shared by every object of the padded shape)."""
    from mango_jax.sim import mjx_batch
    return mjx_batch.compile_count()


def rollout_trajectory(scene: Scene, q: np.ndarray) -> np.ndarray:
    """qpos per step [T, nq] of one grasp q [Q] on the C path (for rendering)."""
    q = check_inputs(scene, np.asarray(q)[None])
    dirs = closing_directions_np(scene, q)
    return c_batch.run(scene, *grasp_states(scene, q, dirs), nthread=1, trajectory=True)["traj"][0]
