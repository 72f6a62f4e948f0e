"""The simulation scene (host side): hand + object as one MuJoCo model with servos and the
protocol's physics, and its MJX model in the hand's padded shape (:mod:`.mjx_batch`)."""
from __future__ import annotations

import dataclasses
import functools
from typing import Any

import mujoco
import numpy as np

from mango_jax import hands as hands_lib
from mango_jax import objects as objects_lib
from mango_jax.sim.config import OBJECT_BODY, OBJECT_CONAFFINITY, OBJECT_CONTYPE, SimConfig


@dataclasses.dataclass(frozen=True, eq=False)
class Scene:
    """A hand + object simulation scene (host side) and its MJX model.

    mj_model: MuJoCo model (hand qpos [Q] first, then the object's free joint [7]).
    act_qadr [nu]: qpos index each position actuator drives.
    obj_body: body id of the object; obj_mass kg; surface [N,3] object samples (closing dirs).
    subtree [J, nbody] bool: bodies moved by each hand joint (its body and descendants).
    hulls: the object's convex hulls (trimesh, mesh frame); mass_props its MassProperties;
    pad: the padded shape of the MJX model (``sim.padding.HullPad``);
    hand_collision: 'primitives' (the converted hand's fitted primitives) or 'hulls' (each
    link's mesh hull, ``sim.hand_hulls``); decomposition: the object's
    ``objects.DecompositionConfig`` (None: the default one); primitives: the opt-in primitive
    substitution's ``objects.PrimitiveConfig`` (None: off, the nominal test), and
    collision_primitives the ``objects.CollisionPrimitive`` geoms it put in place of hulls
    (then ``hulls`` holds only the hulls that stayed; the C path only).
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
    primitives: Any = None
    collision_primitives: tuple = ()

    @functools.cached_property
    def mjx_model(self):
        """The MJX model in the hand's padded shape (``pad``): the hulls padded to its slots
        (unused ones parked far away), its static fields those of the hand's template, so one
        compiled rollout serves every object (see :mod:`mango_jax.sim.mjx_batch`).
        Its physics is ``mj_model``'s; its host-side mesh arrays are the template's."""
        from mango_jax.sim import mjx_batch
        return mjx_batch.object_model(self)

    @property
    def nq(self) -> int:
        return self.mj_model.nq


def _enum(kind, prefix, name):
    try:
        return getattr(kind, f"{prefix}{name.upper()}")
    except AttributeError:
        raise ValueError(f"unknown {kind.__name__} {name!r}") from None


HAND_COLLISIONS = ("primitives", "hulls")
# MuJoCo C's two convex colliders: its native one (the default) and the older MPR one; a second
# reasonable C setting, used as the floor any two judges' agreement is measured against.
C_COLLIDERS = ("native", "mpr")


def set_c_collider(mj_model: mujoco.MjModel, collider: str) -> None:
    """Switch ``mj_model`` (in place) to one of :data:`C_COLLIDERS` (``mjDSBL_NATIVECCD``)."""
    if collider not in C_COLLIDERS:
        raise ValueError(f"collider {collider!r}: choose one of {C_COLLIDERS}")
    bit = int(mujoco.mjtDisableBit.mjDSBL_NATIVECCD)
    flags = int(mj_model.opt.disableflags)
    mj_model.opt.disableflags = (flags | bit) if collider == "mpr" else (flags & ~bit)


def object_hulls(obj, decomposition=None) -> list:
    """Collision hulls of an object (trimesh list, mesh frame): its convex decomposition
    (``decomposition``: an ``objects.DecompositionConfig``; None: the default)."""
    if decomposition is None:
        return objects_lib.convex_decomposition(obj)
    return objects_lib.convex_decomposition(obj, decomposition)


def object_collision(obj, decomposition=None, primitives=None) -> tuple[list, list]:
    """(hulls, primitives) the object collides as: its decomposition's hulls, or with
    ``primitives`` (an ``objects.PrimitiveConfig``) the well-fitted ones replaced by MuJoCo
    primitives (``objects.primitives``: the hulls that stay, the CollisionPrimitives)."""
    hulls = object_hulls(obj, decomposition)
    if primitives is None:
        return hulls, []
    shapes, _ = objects_lib.substitute(obj, hulls, primitives)
    return ([s for s in shapes if not objects_lib.is_primitive(s)],
            [s for s in shapes if objects_lib.is_primitive(s)])


def make_scene(hand, obj, cfg: SimConfig = SimConfig(), visual: bool = False,
               pad=None, hand_collision: str = "primitives", decomposition=None,
               primitives=None) -> Scene:
    """Build the simulation scene of ``hand`` (a Hand or its name) and ``obj`` (an ObjectMesh,
    benchmark name 'dataset+name' or mesh path). ``visual=True`` adds the hand's visual meshes
    and the full object mesh (non-colliding) for rendering. ``pad``: the MJX model's padded
    object shape (``sim.padding.HullPad``; default 8 hulls of 32 vertices, the decomposition's
    bound); every object of one shape shares the hand's compiled MJX rollout.

    Scene variants (the robust-success test, ``sim.variants``; the defaults are the nominal
    test): ``hand_collision='hulls'`` collides each hand link as the convex hull of its mesh
    (``sim.hand_hulls``) instead of its fitted primitive; ``decomposition`` (an
    ``objects.DecompositionConfig``) takes the object's collision hulls from another convex
    decomposition (its mass properties stay those of the nominal solid), and the default ``pad``
    becomes that decomposition's bound."""
    cfg.validate()
    if hand_collision not in HAND_COLLISIONS:
        raise ValueError(f"hand_collision={hand_collision!r}; valid: {HAND_COLLISIONS}")
    hand = hands_lib.load_hand(hand) if isinstance(hand, str) else hand
    obj = obj if isinstance(obj, objects_lib.ObjectMesh) else objects_lib.load_object(obj)
    mp = objects_lib.mass_properties(obj, cfg.density)
    hulls, prims = object_collision(obj, decomposition, primitives)
    if pad is None:
        from mango_jax.sim.padding import DEFAULT_PAD, HullPad
        pad = DEFAULT_PAD if decomposition is None else HullPad.for_decomposition(decomposition)
    model = scene_model(hand, mp, hulls, cfg, visual=visual, visual_mesh=obj.mesh if visual else None,
                        hand_collision=hand_collision, primitives=prims)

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
                 hand_collision=hand_collision, decomposition=decomposition,
                 primitives=primitives, collision_primitives=tuple(prims))


def scene_model(hand, mp, hulls, cfg: SimConfig, visual: bool = False, visual_mesh=None,
                n_slots: int | None = None, hand_collision: str = "primitives",
                primitives=()) -> mujoco.MjModel:
    """The scene's MuJoCo model: hand (Hand), object of mass properties ``mp`` with collision
    ``hulls`` (trimesh list, mesh frame). ``n_slots``: give the object exactly this many hull
    geoms, the ones past ``hulls`` a placeholder parked far away (the MJX path's padded
    shape, :mod:`mango_jax.sim.mjx_batch`); None: one geom per hull (the C path).
    ``visual_mesh``: the object's full mesh as a non-colliding geom (rendering).
    ``hand_collision``: 'primitives' or 'hulls' (see :func:`make_scene`). ``primitives``:
    ``objects.CollisionPrimitive`` geoms of the object beside its hulls (C path only)."""
    if n_slots is not None and len(hulls) > n_slots:
        raise ValueError(f"{len(hulls)} hulls do not fit {n_slots} slots")
    if n_slots is not None and len(primitives):
        raise ValueError("object primitive geoms do not fit the MJX padded shape (hull slots "
                         "only); simulate a scene with primitive substitution on the C path")
    spec = hand.spec(visual=visual)
    if hand_collision == "hulls":
        from mango_jax.sim import hand_hulls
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
        from mango_jax.sim import padding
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
    for k, p in enumerate(primitives):
        body.add_geom(name=f"{OBJECT_BODY}_{p.type}{k}", type=_enum(mujoco.mjtGeom, "mjGEOM_", p.type),
                      pos=list(p.pos), quat=list(p.quat), size=list(p.size),
                      contype=OBJECT_CONTYPE, conaffinity=OBJECT_CONAFFINITY,
                      friction=[cfg.friction, 0.005, 0.0001], condim=cfg.condim, group=3,
                      rgba=[0.9, 0.5, 0.2, 0.6])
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
