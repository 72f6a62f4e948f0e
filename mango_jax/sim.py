"""Grasp simulation test (``benchmark.md``, "Simulation test"): batched MJX and MuJoCo C.

One grasp ``q [Q]`` (the hand model's qpos) is tested as follows, the same on both paths:

1. Scene: the hand (collision geoms only) and the object as a free body at its mesh frame,
   density 500 kg/m^3, collision from its convex decomposition; gravity off; friction 3.0 on
   every hand and object geom.
2. Every hand joint gets a closing direction from the geometry (:func:`closing_directions`).
   Joints start at ``q_outer`` (25% of their range from q towards open) and their position
   targets are ``q_inner`` (15% towards closed); the wrist's six virtual joints are held at the
   grasp's wrist pose by position servos. One gain setting for every hand (:class:`SimConfig`).
3. Closing for ``close_time`` seconds, then a force ``push_scale * m * 9.81`` N at the object's
   centre of mass along +x, +y, +z, -x, -y, -z, ``push_time`` seconds each (``xfrc_applied``).
4. Success: the centre of mass ends within ``success_dist`` of where it was at the end of
   closing, the hand still touches the object, and the rollout did not diverge (NaN, huge
   velocities, or -- on the C path -- MuJoCo's silent state reset, seen as the time going back).

Two backends compute this: ``'mjx'`` (one jitted, vmapped ``lax.scan`` per chunk of grasps, for
accelerators) and ``'c'`` (``mujoco.rollout`` on CPU threads, the reference). ``'auto'`` picks
MJX when JAX has a GPU/TPU and C otherwise. The MJX path compiles once per hand (and config and
chunk size), not per object: the object's hulls are padded to a fixed shape (``HullPad``: 8
slots of 32-vertex hulls by default) and enter the compiled rollout as model data
(:mod:`mango_jax.simtest.mjx_batch`). The C path builds the object's own model (its hulls only).

Robust success (``benchmark.md`` 7): :func:`evaluate_robust` runs the nominal test and every
variant of :data:`ROBUST_VARIANTS` (:mod:`mango_jax.simtest.variants`: hand collision as link-mesh
hulls, a 16-hull object decomposition, joint gains x0.5 and x2, a 2 ms step, impratio 1); a grasp
is robust when it succeeds under all of them. On MJX the variants that change only model data
(gains, step, impratio) run on the nominal scene's compilation; the two that change geoms get
their own padded shape. The nominal ``SimConfig`` defaults are untouched (labels carry them).

Stability: position servos on light finger links are the classic trap (stiff gains at ms steps
diverge, and MuJoCo C then resets the state, which reads as a perfect hold). Here every hand
joint gets armature ``joint_armature`` and a critically damped servo, so its natural frequency
``sqrt(kp / armature)`` times the time step stays far below the explicit-integration limit for
any link mass; damping is integrated implicitly (``implicitfast``).
"""
from __future__ import annotations

import dataclasses
import functools
import os
import sys
from typing import Any

import mujoco
import numpy as np

from . import hands as hands_lib
from . import objects as objects_lib
from .simtest.render import render_strip  # noqa: F401  (public here)
from .simtest.variants import ROBUST_VARIANTS, Variant  # noqa: F401  (public here)

STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS
CONTROL_SPEC = mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_XFRC_APPLIED
PUSH_DIRS = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, 0, 0], [0, -1, 0], [0, 0, -1]],
                     np.float64)
OBJECT_BODY = "sim_object"
# Bumped whenever the library changes the physics beyond SimConfig's fields (it is part of the
# signature judged labels carry, graspdata.sim_signature): 2 = impratio and one servo bandwidth.
PROTOCOL_VERSION = 2
OBJECT_CONTYPE, OBJECT_CONAFFINITY = 1, 2   # collides with hand geoms only (hands.py bits)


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
    chunk: int = 1024                  # grasps per compiled MJX call (memory bound)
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
    directions [B, J] closing direction (+1/-1) of every hand joint; backend 'mjx' or 'c'.
    """
    success: np.ndarray
    displacement: np.ndarray
    contact_count: np.ndarray
    penetration: np.ndarray
    diverged: np.ndarray
    directions: np.ndarray
    backend: str

    def summary(self) -> dict:
        return dict(n=int(len(self.success)), success_rate=float(np.mean(self.success)),
                    diverged=int(self.diverged.sum()),
                    mean_displacement_mm=float(1e3 * np.mean(np.minimum(self.displacement, 1.0))),
                    mean_penetration_mm=float(1e3 * np.mean(self.penetration)),
                    max_penetration_mm=float(1e3 * np.max(self.penetration)))


@dataclasses.dataclass(frozen=True, eq=False)
class Scene:
    """A hand + object simulation scene (host side) and its MJX model.

    mj_model: MuJoCo model (hand qpos [Q] first, then the object's free joint [7]).
    act_qadr [nu]: qpos index each position actuator drives.
    obj_body: body id of the object; obj_mass kg; surface [N,3] object samples (closing dirs).
    subtree [J, nbody] bool: bodies moved by each hand joint (its body and descendants).
    hulls: the object's convex hulls (trimesh, mesh frame); mass_props its MassProperties;
    pad: the padded shape of the MJX model (``simtest.padding.HullPad``);
    hand_collision: 'primitives' (the converted hand's fitted primitives) or 'hulls' (each
    link's mesh hull, ``simtest.hand_hulls``); decomposition: the object's
    ``objects.DecompositionConfig`` (None: the default one).
    """
    hand: Any
    obj_name: str
    cfg: SimConfig
    mj_model: mujoco.MjModel
    act_qadr: np.ndarray
    obj_body: int
    obj_mass: float
    surface: np.ndarray
    subtree: np.ndarray
    n_hulls: int
    hulls: tuple = ()
    mass_props: Any = None
    pad: Any = None
    hand_collision: str = "primitives"
    decomposition: Any = None

    @functools.cached_property
    def mjx_model(self):
        """The MJX model in the hand's padded shape (``pad``): the hulls padded to its slots
        (unused ones parked far away), its static fields those of the hand's template, so one
        compiled rollout serves every object (see :mod:`mango_jax.simtest.mjx_batch`).
        Its physics is ``mj_model``'s; its host-side mesh arrays are the template's."""
        from .simtest import mjx_batch
        return mjx_batch.object_model(self)

    @property
    def nq(self) -> int:
        return self.mj_model.nq


# ----------------------------------------------------------------------------- scene

def _enum(kind, prefix, name):
    try:
        return getattr(kind, f"{prefix}{name.upper()}")
    except AttributeError:
        raise ValueError(f"unknown {kind.__name__} {name!r}") from None


HAND_COLLISIONS = ("primitives", "hulls")


def object_hulls(obj, decomposition=None) -> list:
    """Collision hulls of an object (trimesh list, mesh frame): its convex decomposition
    (``decomposition``: an ``objects.DecompositionConfig``; None: the default)."""
    if decomposition is None:
        return objects_lib.convex_decomposition(obj)
    return objects_lib.convex_decomposition(obj, decomposition)


def make_scene(hand, obj, cfg: SimConfig = SimConfig(), visual: bool = False,
               pad=None, hand_collision: str = "primitives", decomposition=None) -> Scene:
    """Build the simulation scene of ``hand`` (a Hand or its name) and ``obj`` (an ObjectMesh,
    benchmark name 'dataset+name' or mesh path). ``visual=True`` adds the hand's visual meshes
    and the full object mesh (non-colliding) for rendering. ``pad``: the MJX model's padded
    object shape (``simtest.padding.HullPad``; default 8 hulls of 32 vertices, the decomposition's
    bound); every object of one shape shares the hand's compiled MJX rollout.

    Scene variants (the robust-success test, ``simtest.variants``; the defaults are the nominal
    test): ``hand_collision='hulls'`` collides each hand link as the convex hull of its mesh
    (``simtest.hand_hulls``) instead of its fitted primitive; ``decomposition`` (an
    ``objects.DecompositionConfig``) takes the object's collision hulls from another convex
    decomposition (its mass properties stay those of the nominal solid), and the default ``pad``
    becomes that decomposition's bound."""
    cfg.validate()
    if hand_collision not in HAND_COLLISIONS:
        raise ValueError(f"hand_collision={hand_collision!r}; valid: {HAND_COLLISIONS}")
    hand = hands_lib.load_hand(hand) if isinstance(hand, str) else hand
    obj = obj if isinstance(obj, objects_lib.ObjectMesh) else objects_lib.load_object(obj)
    mp = objects_lib.mass_properties(obj, cfg.density)
    hulls = object_hulls(obj, decomposition)
    if pad is None:
        from .simtest.padding import DEFAULT_PAD, HullPad
        pad = DEFAULT_PAD if decomposition is None else HullPad.for_decomposition(decomposition)
    model = scene_model(hand, mp, hulls, cfg, visual=visual, visual_mesh=obj.mesh if visual else None,
                        hand_collision=hand_collision)

    act_qadr = model.jnt_qposadr[model.actuator_trnid[:, 0]].astype(np.int32)
    ob = model.body(OBJECT_BODY).id
    # subtree[j, b]: body b moves with hand joint j (joint's body and its descendants).
    nb = model.nbody
    anc = np.zeros((nb, nb), bool)      # anc[a, b]: a is b or an ancestor of b
    for b in range(nb):
        a = b
        while True:
            anc[a, b] = True
            if a == 0:
                break
            a = model.body_parentid[a]
    jb = model.jnt_bodyid[[model.joint(n).id for n in hand.joint_names[6:]]]
    surface, _ = objects_lib.surface_samples(obj, cfg.n_surface_points, seed=0)
    return Scene(hand=hand, obj_name=obj.name, cfg=cfg, mj_model=model, act_qadr=act_qadr,
                 obj_body=int(ob), obj_mass=float(mp.mass), surface=surface,
                 subtree=anc[jb], n_hulls=len(hulls), hulls=tuple(hulls), mass_props=mp, pad=pad,
                 hand_collision=hand_collision, decomposition=decomposition)


def scene_model(hand, mp, hulls, cfg: SimConfig, visual: bool = False, visual_mesh=None,
                n_slots: int | None = None, hand_collision: str = "primitives") -> mujoco.MjModel:
    """The scene's MuJoCo model: hand (Hand), object of mass properties ``mp`` with collision
    ``hulls`` (trimesh list, mesh frame). ``n_slots``: give the object exactly this many hull
    geoms, the ones past ``hulls`` a placeholder parked far away (the MJX path's padded
    shape, :mod:`mango_jax.simtest.mjx_batch`); None: one geom per hull (the C path).
    ``visual_mesh``: the object's full mesh as a non-colliding geom (rendering).
    ``hand_collision``: 'primitives' or 'hulls' (see :func:`make_scene`)."""
    if n_slots is not None and len(hulls) > n_slots:
        raise ValueError(f"{len(hulls)} hulls do not fit {n_slots} slots")
    spec = hand.spec(visual=visual)
    if hand_collision == "hulls":
        from .simtest import hand_hulls
        hand_hulls.apply(spec, hand)
    elif hand_collision != "primitives":
        raise ValueError(f"hand_collision={hand_collision!r}; valid: {HAND_COLLISIONS}")
    spec.compiler.balanceinertia = True   # open meshes can give inertias MuJoCo rejects
    o = spec.option
    o.timestep = cfg.timestep
    o.gravity = [0.0, 0.0, 0.0]
    o.integrator = _enum(mujoco.mjtIntegrator, "mjINT_", cfg.integrator)
    o.solver = _enum(mujoco.mjtSolver, "mjSOL_", cfg.solver)
    o.cone = _enum(mujoco.mjtCone, "mjCONE_", cfg.cone)
    o.iterations, o.ls_iterations = cfg.iterations, cfg.ls_iterations
    o.impratio = cfg.impratio

    for g in spec.geoms:
        if g.contype or g.conaffinity:
            g.friction = [cfg.friction, 0.005, 0.0001]
            g.condim = cfg.condim
    kv = lambda kp, arm: 2.0 * cfg.damping_ratio * np.sqrt(kp * arm)
    joints = list(spec.joints)
    mimic_followers = {hand.joint_names[i] for i, *_ in hand.mimic}
    for j in joints:
        wrist = j.name in hands_lib.WRIST_JOINTS
        lin = j.type == mujoco.mjtJoint.mjJNT_SLIDE
        if wrist:
            kp, arm = ((cfg.wrist_kp_lin, cfg.wrist_armature_lin) if lin
                       else (cfg.wrist_kp_rot, cfg.wrist_armature_rot))
        else:
            kp, arm = cfg.joint_kp, cfg.joint_armature
        j.armature = arm
        j.damping = [kv(kp, arm), 0.0, 0.0]   # linear damping: implicit in MuJoCo and MJX
        if j.name in mimic_followers:
            continue             # driven by its equality constraint
        a = spec.add_actuator(name=f"servo_{j.name}", target=j.name,
                              trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        a.gainprm[0] = kp
        a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        a.biasprm[0], a.biasprm[1], a.biasprm[2] = 0.0, -kp, 0.0
        if not wrist:
            a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            a.forcerange = [-cfg.joint_force_limit, cfg.joint_force_limit]

    body = spec.worldbody.add_body(name=OBJECT_BODY)
    body.add_freejoint(name=f"{OBJECT_BODY}_free")
    body.explicitinertial = True
    body.mass = float(mp.mass)
    body.ipos = mp.com
    i = mp.inertia
    body.fullinertia = [i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]
    slots = list(hulls)
    if n_slots is not None:
        from .simtest import padding
        slots += [None] * (n_slots - len(hulls))
    for k, h in enumerate(slots):
        parked = h is None
        if parked:
            h = padding.placeholder_hull()
        spec.add_mesh(name=f"{OBJECT_BODY}_hull{k}", uservert=np.asarray(h.vertices, np.float32).ravel(),
                      userface=np.asarray(h.faces, np.int32).ravel())
        g = body.add_geom(name=f"{OBJECT_BODY}_hull{k}", type=mujoco.mjtGeom.mjGEOM_MESH,
                          meshname=f"{OBJECT_BODY}_hull{k}", contype=OBJECT_CONTYPE,
                          conaffinity=OBJECT_CONAFFINITY, friction=[cfg.friction, 0.005, 0.0001],
                          condim=cfg.condim, group=3, rgba=[0.9, 0.5, 0.2, 0.6])
        if parked:
            g.pos = [0.0, 0.0, padding.PARK_DISTANCE]
    if visual_mesh is not None:
        m = visual_mesh
        spec.add_mesh(name=f"{OBJECT_BODY}_visual", uservert=np.asarray(m.vertices, np.float32).ravel(),
                      userface=np.asarray(m.faces, np.int32).ravel())
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"{OBJECT_BODY}_visual",
                      contype=0, conaffinity=0, group=2, rgba=[0.9, 0.6, 0.3, 1])
    for name, val in (("max_contact_points", cfg.max_contact_points),
                      ("max_geom_pairs", cfg.max_geom_pairs)):
        if val > 0:
            spec.add_numeric(name=name, data=[float(val)])
    model = spec.compile()
    if model.nq != hand.nq + 7:
        raise ValueError(f"scene qpos layout unexpected: {model.nq} != {hand.nq} + 7")
    if cfg.gain_scaling == "inertia":
        _scale_gains_by_inertia(model, hand, cfg)
    return model


def _scale_gains_by_inertia(model: mujoco.MjModel, hand, cfg: SimConfig) -> None:
    """One servo bandwidth for every hand joint: kp_j = joint_kp * I_j / joint_armature, the
    torque limit scaled alike and critical damping on I_j, with I_j the joint's diagonal of the joint-space inertia (armature
    plus the links it carries) at the hand's mid-range pose. With one kp for all, a joint that
    carries the whole hand (a wrist-level hinge) lagged the fingers by ~40 ms in a 100 ms closing
    and swung the closed hand into the object (results/sim.md, "Servo bandwidth")."""
    d = mujoco.MjData(model)
    d.qpos[:hand.nq] = 0.5 * (np.asarray(hand.q_lower) + np.asarray(hand.q_upper))
    d.qpos[:6] = 0.0
    d.qpos[hand.nq + 3] = 1.0     # object free joint: unit quaternion
    mujoco.mj_forward(model, d)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, d, full)
    act_of = {int(model.actuator_trnid[a, 0]): a for a in range(model.nu)}
    for name in hand.joint_names[6:]:
        jid = model.joint(name).id
        dof = model.jnt_dofadr[jid]
        inertia = full[dof, dof]
        kp = cfg.joint_kp * inertia / cfg.joint_armature
        model.dof_damping[dof] = 2.0 * cfg.damping_ratio * np.sqrt(kp * inertia)
        if jid in act_of:        # mimic followers have no servo
            a = act_of[jid]
            model.actuator_gainprm[a, 0] = kp
            model.actuator_biasprm[a, 1] = -kp
            model.actuator_forcerange[a] = np.array([-1.0, 1.0]) * cfg.joint_force_limit * inertia / cfg.joint_armature


def servo_gains(scene: Scene) -> dict:
    """Per hand joint: kp (N m/rad or N/m) and damping of the scene's servos."""
    m = scene.mj_model
    out = {}
    for a in range(m.nu):
        jid = int(m.actuator_trnid[a, 0])
        name = m.joint(jid).name
        if name not in hands_lib.WRIST_JOINTS:
            out[name] = dict(kp=float(m.actuator_gainprm[a, 0]), damping=float(m.dof_damping[m.jnt_dofadr[jid]]))
    return out


# ----------------------------------------------------------------------------- controller

def _closing_directions_np(scene: Scene, q: np.ndarray) -> np.ndarray:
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
    return _closing_directions_np(scene, q.reshape(-1, q.shape[-1])).reshape(*q.shape[:-1], -1)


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


def _ramp(cfg: SimConfig, step, xp=np):
    """Fraction of the way from the start targets to q_inner after closing step ``step``
    (numpy or jax.numpy as ``xp``)."""
    return xp.minimum(1.0, (step + 1) * cfg.timestep / cfg.ramp_time)


def _check_inputs(scene: Scene, q) -> np.ndarray:
    q = np.asarray(q)
    if q.ndim != 2:
        raise ValueError(f"q must have shape [B, {scene.hand.nq}] (a batch of grasps), got {q.shape}")
    if len(q) == 0:
        raise ValueError("q is empty; pass at least one grasp")
    return hands_lib.check_q(scene.hand, q)


# ----------------------------------------------------------------------------- MJX path

def _run_mjx(scene: Scene, qpos0, ctrl, qpen):
    """MJX path (same outputs as _run_c): one compiled rollout per hand, the object as data."""
    from .simtest import mjx_batch
    return mjx_batch.run(scene, qpos0, ctrl, qpen)


def mjx_compile_count() -> int:
    """Compilations the MJX rollout holds in this process (one per hand x config x chunk size,
    shared by every object of the padded shape)."""
    from .simtest import mjx_batch
    return mjx_batch.compile_count()


# ----------------------------------------------------------------------------- C path

def _run_c(scene: Scene, qpos0, ctrl, qpen, nthread: int | None = None, trajectory=False):
    """MuJoCo C reference via mujoco.rollout. Same outputs as the MJX path; with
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
                a = _ramp(cfg, np.arange(cfg.close_steps, dtype=float))[None, :, None]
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


# ----------------------------------------------------------------------------- evaluate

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
        return _closing_directions_np(scene, q)
    dirs = np.asarray(directions, np.float32)
    if dirs.shape != (len(q), scene.hand.n_joints):
        raise ValueError(f"directions must have shape [B, J] = {(len(q), scene.hand.n_joints)}, "
                         f"got {dirs.shape}")
    return dirs


def evaluate(hand, obj, q, key=None, cfg: SimConfig = SimConfig(), backend: str = "auto",
             nthread: int | None = None, directions: np.ndarray | None = None) -> SimResult:
    """Run the simulation test on a batch of grasps.

    hand: Hand, hand name, or a Scene (then obj and cfg are taken from it; pass obj=None).
    q [B, Q] grasps (host or device array). key: PRNG key, accepted for API symmetry; the test
    is deterministic (no randomness), so equal inputs give equal labels.
    backend: 'mjx', 'c' or 'auto' (see default_backend). nthread: C threads (default all cores).
    directions [B, J]: closing direction per joint in {-1, 0, +1} instead of the protocol's
    geometric rule (diagnostics only; 0 holds the joint at q).
    """
    del key  # the protocol has no random element
    scene = hand if isinstance(hand, Scene) else make_scene(hand, obj, cfg)
    q = _check_inputs(scene, q)
    if backend == "auto":
        backend = default_backend()
    if backend not in ("mjx", "c"):
        raise ValueError(f"backend={backend!r}; valid: 'auto', 'mjx', 'c'")
    dirs = _directions(scene, q, directions)
    qpos0, ctrl = initial_state(scene, q, dirs)
    qpen = qpos0.copy()
    qpen[:, :q.shape[1]] = q
    raw = (_run_mjx(scene, qpos0, ctrl, qpen) if backend == "mjx"
           else _run_c(scene, qpos0, ctrl, qpen, nthread))
    return _result(raw, dirs, scene.cfg, backend)


# ----------------------------------------------------------------------------- robust success

@dataclasses.dataclass(frozen=True)
class RobustResult:
    """Robust success of a batch of B grasps under V variants (``simtest.variants``).

    nominal: the nominal test's SimResult; variants: the V variant names; results: their
    SimResults (each over all B grasps; with ``prune`` only the nominal successes were run and
    the others read as failures); success [V, B] bool per variant; robust [B] = nominal success
    AND every variant's success; evaluated [V, B]: which grasps each variant actually ran;
    seconds: wall time of the nominal test, then of each variant (scene build + rollout).
    """
    nominal: SimResult
    variants: tuple
    results: tuple
    success: np.ndarray
    robust: np.ndarray
    evaluated: np.ndarray
    seconds: tuple = ()

    def summary(self) -> dict:
        n = int(len(self.robust))
        return dict(n=n, nominal=int(self.nominal.success.sum()), robust=int(self.robust.sum()),
                    robust_rate=float(self.robust.mean()),
                    per_variant={v: int(s.sum()) for v, s in zip(self.variants, self.success)})


def variant_scene(hand, obj, variant, cfg: SimConfig = SimConfig()) -> Scene:
    """The scene of one robust-success variant (``simtest.variants.Variant``) of the nominal
    config ``cfg``."""
    return make_scene(hand, obj, variant.sim_config(cfg), **variant.scene_kwargs())


def _pruned_result(r: SimResult, keep: np.ndarray, B: int) -> SimResult:
    """A SimResult over B grasps from one over the grasps ``keep``; the others fail."""
    def full(x, fill):
        out = np.full((B,) + x.shape[1:], fill, x.dtype)
        out[keep] = x
        return out
    return SimResult(success=full(r.success, False), displacement=full(r.displacement, np.inf),
                     contact_count=full(r.contact_count, 0), penetration=full(r.penetration, np.nan),
                     diverged=full(r.diverged, False), directions=full(r.directions, 0),
                     backend=r.backend)


def evaluate_robust(hand, obj, q, backend: str = "auto", variants=None,
                    cfg: SimConfig = SimConfig(), nthread: int | None = None,
                    prune: bool = False) -> RobustResult:
    """Robust success (``benchmark.md`` 7): the nominal test (``cfg``) and every variant of
    ``variants`` (default :data:`ROBUST_VARIANTS`) on the batch q [B, Q]; robust = success
    under all of them. hand, obj as for :func:`evaluate` (names, Hand / ObjectMesh; a Scene as
    ``hand`` is the nominal scene; obj then None for a benchmark object, else its ObjectMesh). Every variant uses the nominal closing
    directions (no variant changes what they depend on: keypoints, object surface samples).
    prune=True runs the variants only on the nominal successes (the rest cannot be robust).
    On MJX the data variants reuse the nominal scene's compilation; shape variants compile
    their own (one per hand each)."""
    from .simtest import variants as variants_lib
    variants = variants_lib.ROBUST_VARIANTS if variants is None else tuple(variants)
    if isinstance(hand, Scene):
        nominal_scene = hand
        hand, cfg = nominal_scene.hand, nominal_scene.cfg
        if obj is None:
            obj = objects_lib.load_object(nominal_scene.obj_name)
    else:
        hand = hands_lib.load_hand(hand) if isinstance(hand, str) else hand
        obj = obj if isinstance(obj, objects_lib.ObjectMesh) else objects_lib.load_object(obj)
        nominal_scene = make_scene(hand, obj, cfg)
    import time
    t0 = time.perf_counter()
    q = _check_inputs(nominal_scene, q)
    dirs = _closing_directions_np(nominal_scene, q)
    nom = evaluate(nominal_scene, None, q, backend=backend, nthread=nthread, directions=dirs)
    seconds = [time.perf_counter() - t0]
    B = len(q)
    keep = nom.success.copy() if prune else np.ones(B, bool)
    results, evaluated = [], []
    for v in variants:
        t0 = time.perf_counter()
        if not keep.any():
            r = _pruned_result(SimResult(*(np.zeros((0,) + x.shape[1:], x.dtype) for x in
                                           (nom.success, nom.displacement, nom.contact_count,
                                            nom.penetration, nom.diverged, nom.directions)),
                                         backend=nom.backend), keep, B)
        else:
            sc = variant_scene(hand, obj, v, cfg)
            r = evaluate(sc, None, q[keep], backend=backend, nthread=nthread, directions=dirs[keep])
            if prune:
                r = _pruned_result(r, keep, B)
        results.append(r)
        evaluated.append(keep.copy())
        seconds.append(time.perf_counter() - t0)
    success = (np.stack([r.success for r in results]) if results else np.zeros((0, B), bool))
    robust = nom.success & np.all(success, 0)
    return RobustResult(nominal=nom, variants=tuple(v.name for v in variants), results=tuple(results),
                        success=success, robust=robust,
                        evaluated=np.stack(evaluated) if evaluated else np.zeros((0, B), bool),
                        seconds=tuple(seconds))


# ----------------------------------------------------------------------------- rendering

def rollout_trajectory(scene: Scene, q: np.ndarray) -> np.ndarray:
    """qpos per step [T, nq] of one grasp q [Q] on the C path (for rendering)."""
    q = _check_inputs(scene, np.asarray(q)[None])
    dirs = _closing_directions_np(scene, q)
    qpos0, ctrl = initial_state(scene, q, dirs)
    qpen = qpos0.copy()
    qpen[:, :q.shape[1]] = q
    return _run_c(scene, qpos0, ctrl, qpen, nthread=1, trajectory=True)["traj"][0]


# ----------------------------------------------------------------------------- CLI

def main(argv: list[str] | None = None) -> int:
    """``python -m mango_jax.sim``: the simulation test on a file of grasps
    (:mod:`mango_jax.simtest.cli`)."""
    from .simtest import cli
    return cli.main(argv)


if __name__ == "__main__":
    sys.exit(main())
