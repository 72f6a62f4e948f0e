"""The simulation test's protocol settings and its per-grasp result (host side, no JAX).

One physics setting for every hand (:class:`SimConfig`); labels carry it (with
:data:`PROTOCOL_VERSION`), see ``mango_jax.dataset.sim_signature``.
"""
from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS
CONTROL_SPEC = mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_XFRC_APPLIED
PUSH_DIRS = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, 0, 0], [0, -1, 0], [0, 0, -1]],
                     np.float64)
OBJECT_BODY = "sim_object"
# Bumped whenever the library changes the physics beyond SimConfig's fields (it is part of the
# signature judged labels carry, dataset.sim_signature): 2 = impratio and one servo bandwidth.
PROTOCOL_VERSION = 2
OBJECT_CONTYPE, OBJECT_CONAFFINITY = 1, 2   # collides with hand geoms only (hands.mjcf bits)


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """Simulation protocol and the one physics setting used for every hand.

    Units: seconds, metres, kg, radians; joint gains in N m/rad (N/m for slides).
    """
    timestep: float = 0.005            # one fixed integrator step (protocol: <= 5 ms)
    close_time: float = 1.0
    # Servo targets move linearly from q_outer to q_inner over this time (0: a step to q_inner,
    # the protocol as judged so far). A diagnostic: slower closing lowers the impact when one
    # digit arrives first (results/sim.md, "Thumb first"); not used for any recorded label.
    ramp_time: float = 0.0
    push_time: float = 1.0
    push_scale: float = 0.5            # push force = push_scale * m_object * 9.81 N
    success_dist: float = 0.02         # m
    outer_frac: float = 0.25           # q_outer: this fraction of each joint range towards open
    inner_frac: float = 0.15           # q_inner: this fraction towards closed
    friction: float = 3.0              # sliding friction on every hand and object geom
    density: float = 500.0             # kg/m^3
    # Hand joints: critically damped position servos with armature (see module docstring).
    joint_kp: float = 3.0              # N m/rad (10 flung light objects out of marginal grasps)
    joint_armature: float = 0.004      # kg m^2: w = sqrt(kp/armature) = 27 rad/s, w*dt = 0.14
    # "inertia": every joint's kp scaled by its inertia over joint_armature, so all joints close
    # at the one bandwidth w (see _scale_gains_by_inertia); "none": joint_kp on every joint.
    gain_scaling: str = "inertia"
    joint_force_limit: float = 5.0     # N m; caps the servo torque
    # Wrist: six virtual joints held by stiff servos (armature bounds the frequency likewise).
    wrist_kp_lin: float = 5000.0       # N/m
    wrist_armature_lin: float = 1.0    # kg
    wrist_kp_rot: float = 200.0        # N m/rad
    wrist_armature_rot: float = 0.05   # kg m^2
    damping_ratio: float = 1.0         # servo damping as a fraction of critical (on armature)
    integrator: str = "implicitfast"
    solver: str = "newton"
    iterations: int = 4
    ls_iterations: int = 8
    cone: str = "elliptic"             # pyramidal at friction 3 made MJX and C disagree far more
    # Friction-to-normal impedance ratio (elliptic cones). At 1, MuJoCo's soft friction lets a
    # held object creep ~1 cm/s under the push with four digits on it, a solver artefact and not
    # Coulomb friction at mu 3. Higher values stop more of it but split MJX from C: barrett's
    # agreement stays 92% at 3, falls to 90% at 5 and 80% at 10 (results/sim.md, "Creep").
    impratio: float = 3.0
    condim: int = 3
    max_contact_points: int = 64       # MJX contact budget (most penetrating kept); -1: all
    max_geom_pairs: int = -1           # MJX broad-phase budget of geom pairs; -1: all
    n_surface_points: int = 512        # object samples that decide closing directions
    diverge_speed: float = 1e3         # any |qvel| above this (m/s, rad/s) = diverged
    chunk: int = 1024                  # grasps per compiled MJX call (memory bound; capped on the
                                       # CPU where jaxlib would split LAPACK: mjx_batch.chunk_size)
    c_chunk: int = 64                  # grasps per mujoco.rollout call

    @property
    def close_steps(self) -> int:
        return int(round(self.close_time / self.timestep))

    @property
    def push_steps(self) -> int:
        return int(round(self.push_time / self.timestep))

    @property
    def total_steps(self) -> int:
        return self.close_steps + 6 * self.push_steps

    def validate(self) -> None:
        if not 0 < self.timestep <= 0.005:
            raise ValueError(f"SimConfig.timestep={self.timestep} must be in (0, 0.005] s "
                             "(the protocol fixes at most 5 ms)")
        if self.gain_scaling not in ("inertia", "none"):
            raise ValueError(f"SimConfig.gain_scaling={self.gain_scaling!r}; valid: 'inertia', 'none'")
        if not 0 <= self.ramp_time <= self.close_time:
            raise ValueError(f"SimConfig.ramp_time={self.ramp_time} must be in [0, close_time]")
        for f in ("close_time", "push_time", "impratio", "joint_kp", "joint_armature", "wrist_kp_lin",
                  "wrist_kp_rot", "wrist_armature_lin", "wrist_armature_rot", "density"):
            if not getattr(self, f) > 0:
                raise ValueError(f"SimConfig.{f}={getattr(self, f)} must be positive")


@dataclasses.dataclass(frozen=True)
class SimResult:
    """Per-grasp outcome, host numpy arrays of length B.

    success [B] bool; displacement [B] m (object COM, end of closing -> end of pushes);
    contact_count [B] hand-object contacts at the end; penetration [B] m (max hand-object
    penetration at the input pose q, before simulation); diverged [B] bool;
    directions [B, J] closing direction (+1/-1) of every hand joint; backend 'mjx' or 'c';
    com [B, 7, 3] the object's centre of mass at the end of closing and of each push (PUSH_DIRS
    order), for diagnostics (None where a result was not made by a rollout).
    """
    success: np.ndarray
    displacement: np.ndarray
    contact_count: np.ndarray
    penetration: np.ndarray
    diverged: np.ndarray
    directions: np.ndarray
    backend: str
    com: np.ndarray | None = None

    def summary(self) -> dict:
        return dict(n=int(len(self.success)), success_rate=float(np.mean(self.success)),
                    diverged=int(self.diverged.sum()),
                    mean_displacement_mm=float(1e3 * np.mean(np.minimum(self.displacement, 1.0))),
                    mean_penetration_mm=float(1e3 * np.mean(self.penetration)),
                    max_penetration_mm=float(1e3 * np.max(self.penetration)))
