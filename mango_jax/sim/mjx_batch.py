"""MJX path of the simulation test: one compiled rollout per hand, the object passed as data.

``jax.jit`` keys its cache on an ``mjx.Model``'s static fields (its numpy arrays and ints: geom
types and contact bits, which fix MJX's collision groups; the mesh arrays; sizes) and bakes
them into the compiled function; the model's jax arrays (geom poses and sizes, masses and
inertias, the convex data MJX's colliders read, ...) are data. The object therefore enters as
data once every object's model has the same static fields:

- **hull slots**: the object body carries exactly ``HullPad.n_hulls`` mesh geoms with the
  same contact bits. An object with fewer hulls fills the rest with a placeholder (a 1 cm
  tetrahedron) placed ``PARK_DISTANCE`` from its body, where no hand geom ever reaches it
  (its contacts always have positive distance, so they never become active constraints).
- **convex data** (``Model._impl.mesh_convex``: vertices, polygon faces, face normals, edges,
  the faces' normals at each edge) of every slot padded to one shape by repeating the last
  entry (MJX pads a hull's polygons to one vertex count the same way). MJX's convex colliders
  read these through max / argmax / argmin, which a repeated entry cannot change (ties go to
  the first, real, entry): against a sphere or capsule a padded hull gives bit-identical
  contacts, against a box the same contacts with depths and points to float32 rounding (~1e-9
  m; XLA's arithmetic on the box's polygons padded to 20 vertices instead of the hull's own
  count). tests/test_sim.py checks both.
  The one exception: ``convex_convex`` (box against hull) orders the pair by vertex count,
  a static choice; a hull with fewer vertices than a box (8) is swapped there before padding
  and not after (3 hulls of 549, the training set's pyramids; none in the test split).
- **static mesh arrays** (``mesh_vert``, ``mesh_graph``, ... which MJX reads only inside
  ``put_model``, to build the convex data above) and frame flags that MJX does not read
  (``body_sameframe``, ``geom_sameframe``) come from a template scene of the same hand whose
  slots all hold the placeholder. :func:`object_model` checks that no other static field
  differs from the template's, so a field MJX does read can never be silently replaced.

:func:`rollout` is one module-level jitted function; its static arguments are the protocol
(``SimConfig`` reduced to :func:`compile_config`) and the hand's indices, so its cache holds
one compilation per hand, compile config, padded shape, hand collision and chunk size, shared
by every object of the padded shape and by every config that differs only in ``DATA_FIELDS``
(gains, timestep, impratio, ...: the robust-success variants of ``variants.py`` that change
model data only). :func:`rollout_stacked` runs the scenes of one padded shape in one batch (their
models stacked, each grasp gathering its own): the batched model changes float rounding, so
marginal grasps' displacements move by millimetres as with any batch-size change (labels of the
well-separated test grasps are unchanged, tests/test_sim.py).
"""
from __future__ import annotations

import dataclasses
import functools
import re

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx
from mujoco.mjx._src import mesh as mjx_mesh
from mujoco.mjx._src.types import ConvexMesh

from mango_jax import objects as objects_lib
from mango_jax.rotations import PRECISION
from mango_jax.sim.config import OBJECT_BODY, PUSH_DIRS, SimConfig
from mango_jax.sim.padding import DEFAULT_PAD, MAX_FACE_VERTICES, PARK_DISTANCE, HullPad  # noqa: F401
from mango_jax.sim.scene import scene_model

assert MAX_FACE_VERTICES == mjx_mesh._MAX_HULL_FACE_VERTICES, "MJX changed its polygon bound"

# Static fields that may differ between objects of one padded shape (read by MJX only in
# put_model, or not at all); every other static field must equal the template's.
_OBJECT_STATIC_PREFIXES = ("mesh_", "nmesh")
_OBJECT_STATIC = {"body_sameframe", "geom_sameframe", "signature",
                  "_impl.geom_rbound_hfield"}     # a copy of geom_rbound, read for hfields only


def pad_convex(c: ConvexMesh, pad: HullPad, name: str = "hull") -> ConvexMesh:
    """One hull's MJX convex data padded to ``pad``'s shape by repeating the last vertex, face,
    polygon vertex and edge (see the module docstring for why results are unchanged)."""
    vert, face, fn, edge, efn = (np.asarray(x) for x in
                                 (c.vert, c.face, c.face_normal, c.edge, c.edge_face_normal))
    have = dict(n_vert=len(vert), n_face=len(face), face_vert=face.shape[1], n_edge=len(edge))
    over = {k: v for k, v in have.items() if v > getattr(pad, k)}
    if over:
        raise ValueError(f"{name}: convex data {have} exceeds the padded shape {pad} in {over}")
    grow = lambda n, k: (0, getattr(pad, k) - n)
    vert = np.pad(vert, (grow(len(vert), "n_vert"), (0, 0)), "edge")
    face = np.pad(face, (grow(len(face), "n_face"), grow(face.shape[1], "face_vert"), (0, 0)), "edge")
    fn = np.pad(fn, (grow(len(fn), "n_face"), (0, 0)), "edge")
    edge = np.pad(edge, (grow(len(edge), "n_edge"), (0, 0)), "edge")
    efn = np.pad(efn, (grow(len(efn), "n_edge"), (0, 0), (0, 0)), "edge")
    return ConvexMesh(*(jnp.asarray(x, getattr(c, f).dtype) for x, f in
                        zip((vert, face, fn, edge, efn),
                            ("vert", "face", "face_normal", "edge", "edge_face_normal"))))


def _put_padded(m: mujoco.MjModel, pad: HullPad, name: str):
    """mjx.put_model of a padded scene model, its hull slots' convex data padded to ``pad``."""
    mx = mjx.put_model(m, device=jax.local_devices()[0])   # not process 0's (jax.distributed)
    ob = m.body(OBJECT_BODY).id
    slots = np.flatnonzero(m.geom_bodyid == ob)
    slots = slots[m.geom_type[slots] == mujoco.mjtGeom.mjGEOM_MESH]
    slots = slots[(m.geom_contype[slots] | m.geom_conaffinity[slots]) > 0]
    if len(slots) != pad.n_hulls:
        raise RuntimeError(f"{name}: {len(slots)} colliding hull geoms, expected {pad.n_hulls}")
    convex = list(mx._impl.mesh_convex)
    for k, g in enumerate(slots):
        mid = int(m.geom_dataid[g])
        convex[mid] = pad_convex(convex[mid], pad, f"{name} hull {k}")
    return mx.replace(_impl=mx._impl.replace(mesh_convex=tuple(convex)))


def _static_fields(x, prefix: str = "") -> dict:
    """name -> value of every static (non-jax-array) field of an MJX pytree node, nested."""
    out = {}
    for f in dataclasses.fields(x):
        v, name = getattr(x, f.name), prefix + f.name
        if isinstance(v, jax.Array) or v is None:
            continue
        if dataclasses.is_dataclass(v):
            out.update(_static_fields(v, name + "."))
        elif isinstance(v, tuple) and any(dataclasses.is_dataclass(e) for e in v):
            for i, e in enumerate(v):
                if e is not None:
                    out.update(_static_fields(e, f"{name}[{i}]."))
        else:
            out[name] = v
    return out


def _equal(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.shape == b.shape and a.dtype == b.dtype and np.array_equal(a, b)
    return type(a) is type(b) and a == b


def static_differences(mx_a, mx_b) -> list[str]:
    """Names of the static fields in which two MJX models differ."""
    a, b = _static_fields(mx_a), _static_fields(mx_b)
    return sorted(k for k in a.keys() | b.keys()
                  if k not in a or k not in b or not _equal(a[k], b[k]))


def _object_static(name: str) -> bool:
    return name.startswith(_OBJECT_STATIC_PREFIXES) or name in _OBJECT_STATIC


# SimConfig fields that reach the MJX rollout only through the model's jax arrays (timestep and
# impratio in mjx.Option, servo gains, damping, armature and force limits in the actuator and
# dof arrays, friction in geom_friction, mass through the density) or through host-side code
# (initial state, push force, success test, closing directions; the phase durations through the
# step count, an argument). Configs that differ only in these share one compilation: the rollout
# is compiled for the config with these fields at their defaults (compile_config) and reads their
# values from the model, the number of steps per phase included. object_model checks that a scene of such a config has exactly the static fields of
# the hand's template, so a field that did change a static one would raise, not recompile
# silently.
DATA_FIELDS = ("timestep", "close_time", "push_time", "impratio", "joint_kp", "joint_armature",
               "joint_force_limit", "gain_scaling", "damping_ratio", "wrist_kp_lin", "wrist_kp_rot",
               "wrist_armature_lin", "wrist_armature_rot", "friction", "density", "push_scale",
               "success_dist", "outer_frac", "inner_frac", "n_surface_points")


def compile_config(cfg: SimConfig) -> SimConfig:
    """The config the rollout is compiled for: ``cfg`` with every DATA_FIELDS entry at its
    default (those values come from the model's arrays at run time)."""
    nominal = SimConfig()
    return dataclasses.replace(cfg, **{f: getattr(nominal, f) for f in DATA_FIELDS})


_TEMPLATES: dict = {}


def template(hand, cfg: SimConfig, pad: HullPad = DEFAULT_PAD, hand_collision: str = "primitives"):
    """(template mjx.Model, its treedef, its leaves' shapes) of a hand: the padded scene with
    every slot the placeholder. Built once per hand, compile config (``compile_config``),
    padded shape and hand collision."""
    cfg = compile_config(cfg)
    key = (hand.name, int(hand.mj_model.signature), hand.nq, cfg, pad, hand_collision)
    if key not in _TEMPLATES:
        mp = objects_lib.MassProperties(volume=1e-4, mass=0.05, com=np.full(3, 1e-3),
                                        inertia=np.eye(3) * 1e-5)
        m = scene_model(hand, mp, [], cfg, n_slots=pad.n_hulls, hand_collision=hand_collision)
        mx = _put_padded(m, pad, f"{hand.name} template")
        leaves, treedef = jax.tree_util.tree_flatten(mx)
        _TEMPLATES[key] = (mx, treedef, [(x.shape, x.dtype) for x in leaves])
    return _TEMPLATES[key]


def object_model(scene):
    """The MJX model of a scene in its hand's padded shape: the object's geometry, mass and
    inertia are in its jax arrays, as are the config's DATA_FIELDS (gains, timestep, impratio,
    ...); its static fields are the hand's template's, so every object of the shape and every
    config with the same compile_config share one compiled :func:`rollout`."""
    pad = scene.pad
    if getattr(scene, "collision_primitives", ()):
        raise ValueError(f"{scene.obj_name}: the scene's object has primitive geoms (primitive "
                         "substitution); the MJX padded shape holds hulls only: use backend='c'")
    pad.check(scene.n_hulls, scene.obj_name)
    hc = getattr(scene, "hand_collision", "primitives")
    m = scene_model(scene.hand, scene.mass_props, scene.hulls, scene.cfg, n_slots=pad.n_hulls,
                        hand_collision=hc)
    mx = _put_padded(m, pad, scene.obj_name)
    t_mx, t_def, t_shapes = template(scene.hand, scene.cfg, pad, hc)
    bad = [k for k in static_differences(mx, t_mx) if not _object_static(k)]
    if bad:
        raise RuntimeError(f"{scene.obj_name}: static model fields {bad} differ from the hand's "
                           "template; the padded scene would need its own compilation")
    leaves, treedef = jax.tree_util.tree_flatten(mx)
    shapes = [(x.shape, x.dtype) for x in leaves]
    if treedef.num_leaves != t_def.num_leaves or shapes != t_shapes:
        raise RuntimeError(f"{scene.obj_name}: padded model arrays differ in shape from the template")
    return jax.tree_util.tree_unflatten(t_def, leaves)


# ----------------------------------------------------------------------------- rollout

# MJX's products in full float32 (rotations.PRECISION): a GPU's default for a float32
# matmul is TF32 (a 10-bit mantissa), which MuJoCo Playground's README names as a cause of
# unstable MJX physics on Ampere and later cards. None is JAX's default (an A/B of
# experiments/sim_agreement.py --default-matmul-precision).
MATMUL_PRECISION = PRECISION

def _rollout_one(mx, force, n_steps, qpos, u, qp, *, cfg: SimConfig, ob: int, act_qadr: tuple):
    """One grasp's rollout (see :func:`rollout`): qpos [nq], u [nu], qp [nq] -> dict of its results."""
    # Set at trace time, so it holds inside any caller's jit.
    with jax.default_matmul_precision(MATMUL_PRECISION):
        return _rollout_body(mx, force, n_steps, qpos, u, qp, cfg=cfg, ob=ob, act_qadr=act_qadr)


def _rollout_body(mx, force, n_steps, qpos, u, qp, *, cfg: SimConfig, ob: int, act_qadr: tuple):
    forces = jnp.concatenate([jnp.zeros((1, 3), force.dtype), force])              # [7, 3]
    closing = jnp.arange(7) == 0
    qadr = jnp.asarray(np.asarray(act_qadr, np.int32))
    d0 = mjx.make_data(mx)

    def contacts(d):
        return d._impl.contact.dist

    dp = mjx.collision(mx, mjx.kinematics(mx, d0.replace(qpos=qp)))
    pen = jnp.maximum(0.0, -jnp.min(contacts(dp), initial=jnp.inf))
    u0 = qpos[qadr]
    d = d0.replace(qpos=qpos, ctrl=u)

    def phase(carry, xs):
        f, is_close = xs
        d, bad = carry
        xfrc = jnp.zeros_like(d.xfrc_applied).at[ob, :3].set(f)
        d = d.replace(xfrc_applied=xfrc)

        def step(i, c):
            d, bad = c
            if cfg.ramp_time > 0:
                ramp = jnp.minimum(1.0, (i + 1).astype(mx.opt.timestep.dtype) * mx.opt.timestep
                                   / cfg.ramp_time)     # controller.ramp at the model's timestep
                a = jnp.where(is_close, ramp, 1.0)
                d = d.replace(ctrl=u0 + a * (u - u0))
            d = mjx.step(mx, d)
            bad = bad | ~jnp.all(jnp.isfinite(d.qpos)) | (jnp.max(jnp.abs(d.qvel)) > cfg.diverge_speed)
            return d, bad

        d, bad = jax.lax.fori_loop(0, n_steps, step, (d, bad))
        return (d, bad), d.xipos[ob]

    (d, bad), com = jax.lax.scan(phase, (d, jnp.zeros((), bool)), (forces, closing))
    ncon = jnp.sum(contacts(d) <= 0.0)
    return dict(com=com, bad=bad, ncon=ncon, pen=pen)


@functools.partial(jax.jit, static_argnames=("cfg", "ob", "act_qadr"))
def rollout(mx, force, n_steps, qpos0, ctrl, qpen, *, cfg: SimConfig, ob: int, act_qadr: tuple):
    """mx: padded scene model; force [6, 3] push forces (N); n_steps []: integrator steps per
    phase (data, so a config of another timestep shares the compilation); qpos0 [B, nq],
    ctrl [B, nu], qpen [B, nq] (pose for penetration) -> dict com [B, 7, 3], bad [B], ncon [B],
    pen [B]. ``cfg`` is a compile_config: the physics values come from ``mx``."""
    one = functools.partial(_rollout_one, mx, force, n_steps, cfg=cfg, ob=ob, act_qadr=act_qadr)
    return jax.vmap(one)(qpos0, ctrl, qpen)


@functools.partial(jax.jit, static_argnames=("cfg", "ob", "act_qadr"))
def rollout_stacked(mxs, forces, idx, n_steps, qpos0, ctrl, qpen, *, cfg: SimConfig, ob: int,
                    act_qadr: tuple):
    """:func:`rollout` over several scenes of one padded shape in one batch: mxs the scenes'
    models stacked on a leading axis [M], forces [M, 6, 3], idx [B] int32 (each grasp's scene);
    the rest as :func:`rollout`. Each grasp gathers its own model (MJX vmaps over model data),
    so a batch mixes objects freely and keeps a GPU busy where one object has few grasps."""
    def one(i, qpos, u, qp):
        mx = jax.tree_util.tree_map(lambda x: x[i], mxs)
        return _rollout_one(mx, forces[i], n_steps, qpos, u, qp, cfg=cfg, ob=ob, act_qadr=act_qadr)
    return jax.vmap(one)(idx, qpos0, ctrl, qpen)


def compile_count() -> int:
    """Compilations :func:`rollout` holds (one per hand x compile config x padded shape x hand
    collision x chunk size; :func:`rollout_stacked` adds one per hand x ... x chunk size)."""
    return rollout._cache_size() + rollout_stacked._cache_size()


def _static(scene) -> dict:
    return dict(cfg=compile_config(scene.cfg), ob=scene.obj_body,
                act_qadr=tuple(int(i) for i in scene.act_qadr))


def _push_force(scene, dt):
    """[6, 3] the protocol's push forces on the scene's object (N)."""
    return jnp.asarray(PUSH_DIRS * scene.cfg.push_scale * scene.obj_mass * 9.81, dt)


# jaxlib 0.10.0-0.11.0 splits a batched LAPACK call over XLA's CPU thread pool once the batch holds
# LAPACK_MIN_WORK FLOP, and waits for the pieces on the pool it runs on itself: when every pool
# thread is inside such a call at once, nothing runs the pieces and the process hangs (an MJX
# rollout on 2 cores, experiments/results/cpu_hang.md). MJX's LAPACK calls are its nv x nv Cholesky
# factorisations (nv^3 / 3 FLOP by jaxlib's count) and solves (nv^2), batched over the chunk, so on
# the CPU the chunk is capped below that line and they run inline.
LAPACK_FAN_OUT = ((0, 10, 0), (0, 11, 1))     # jaxlib versions [from, to) that split
LAPACK_MIN_WORK = 200_000                     # jaxlib's kMinWorkPerTask (lapack_kernels.cc)


@functools.cache
def _jaxlib_splits() -> bool:
    import jaxlib.version
    v = tuple(int(p) for p in re.findall(r"\d+", jaxlib.version.__version__)[:3])
    return LAPACK_FAN_OUT[0] <= v < LAPACK_FAN_OUT[1]


def lapack_splits(platform: str) -> bool:
    """Whether batched LAPACK calls on ``platform`` (a device's platform) split (see above)."""
    return platform == "cpu" and _jaxlib_splits()


def lapack_inline_chunk(chunk: int, nv: int) -> int:
    """The largest chunk <= ``chunk`` whose batched nv x nv Cholesky stays under
    :data:`LAPACK_MIN_WORK` (at least 1)."""
    return max(1, min(chunk, (LAPACK_MIN_WORK - 1) // max(nv ** 3 // 3, nv * nv)))


def chunk_size(cfg: SimConfig, mx, B: int) -> int:
    """Grasps per compiled call for the MJX model ``mx``: ``cfg.chunk``, at most B, capped where
    the model's device would split LAPACK calls."""
    platform = next(iter(mx.qpos0.devices())).platform
    chunk = lapack_inline_chunk(cfg.chunk, mx.nv) if lapack_splits(platform) else cfg.chunk
    return min(chunk, B)


def _chunks(B: int, chunk: int, arrays, call) -> dict:
    """call(*chunk_of_arrays) over chunks of ``chunk`` rows (the last padded by repeating its last
    row, so one compilation serves every chunk) -> the results concatenated, host arrays."""
    out = []
    for s in range(0, B, chunk):
        part = [x[s:s + chunk] for x in arrays]
        pad = chunk - len(part[0])
        if pad:
            part = [np.concatenate([x, np.repeat(x[-1:], pad, 0)]) for x in part]
        r = call(*part)
        out.append({k: np.asarray(v)[:chunk - pad] for k, v in r.items()})
    return {k: np.concatenate([o[k] for o in out]) for k in out[0]}


def run(scene, qpos0, ctrl, qpen) -> dict:
    """The MJX path of ``sim.evaluate``: chunks of ``cfg.chunk`` grasps (the last one padded so
    one compilation serves every chunk) -> dict of host arrays, as ``c_batch.run``."""
    cfg, mx = scene.cfg, scene.mjx_model
    if cfg.close_steps != cfg.push_steps:
        raise ValueError("the MJX path needs close_time == push_time (one loop length)")
    dt = mx.qpos0.dtype    # float32, or float64 under JAX_ENABLE_X64
    force, n_steps = _push_force(scene, dt), jnp.asarray(cfg.close_steps, jnp.int32)
    call = functools.partial(rollout, mx, force, n_steps, **_static(scene))
    return _chunks(len(qpos0), chunk_size(cfg, mx, len(qpos0)),
                   [np.asarray(x) for x in (qpos0, ctrl, qpen)],
                   lambda a, b, c: call(*(jnp.asarray(x, dt) for x in (a, b, c))))


MODEL_SLOTS = 64    # scenes per rollout_stacked stack (a fixed shape: one compilation per hand)


def check_batchable(scenes) -> None:
    """Raise ValueError unless the scenes can share one :func:`rollout_stacked` batch."""
    s0 = scenes[0]
    for sc in scenes:
        if sc.cfg.close_steps != sc.cfg.push_steps:
            raise ValueError("the MJX path needs close_time == push_time (one loop length)")
        if (_static(sc) != _static(s0) or sc.cfg.close_steps != s0.cfg.close_steps
                or sc.pad != s0.pad or sc.hand.name != s0.hand.name
                or getattr(sc, "hand_collision", "primitives") != getattr(s0, "hand_collision", "primitives")):
            raise ValueError(f"scenes {s0.hand.name}/{s0.obj_name} and {sc.hand.name}/{sc.obj_name}: one "
                             "MJX batch needs one hand, compile config, step count, padded shape and "
                             "hand collision; judge the others in their own evaluate_many call")


def run_many(scenes, qpos0s, ctrls, qpens) -> list[dict]:
    """:func:`run` for several scenes of one hand and padded shape at once (``sim.evaluate_many``):
    their grasps share chunks of ``cfg.chunk`` (:func:`rollout_stacked`) -> one dict per scene."""
    if len(scenes) < 2:     # one scene: the plain rollout (its model is not gathered per grasp)
        return [run(sc, *x) for sc, *x in zip(scenes, qpos0s, ctrls, qpens)]
    check_batchable(scenes)
    s0 = scenes[0]
    if len(scenes) > MODEL_SLOTS:      # more scenes than one compiled stack holds: in parts
        k = MODEL_SLOTS
        return [r for i in range(0, len(scenes), k)
                for r in run_many(scenes[i:i + k], qpos0s[i:i + k], ctrls[i:i + k], qpens[i:i + k])]
    # The stack always has MODEL_SLOTS models (the last repeated), so any number of scenes
    # shares one compilation.
    mxs = [sc.mjx_model for sc in scenes]
    mxs += mxs[-1:] * (MODEL_SLOTS - len(mxs))
    dt = mxs[0].qpos0.dtype
    stacked = jax.tree_util.tree_map(lambda *x: jnp.stack(x), *mxs)
    forces = [_push_force(sc, dt) for sc in scenes]
    forces = jnp.stack(forces + forces[-1:] * (MODEL_SLOTS - len(forces)))
    sizes = [len(q) for q in qpos0s]
    idx = np.repeat(np.arange(len(scenes), dtype=np.int32), sizes)
    arrays = [idx] + [np.concatenate([np.asarray(x) for x in xs]) for xs in (qpos0s, ctrls, qpens)]
    n_steps = jnp.asarray(s0.cfg.close_steps, jnp.int32)
    call = functools.partial(rollout_stacked, stacked, forces, **_static(s0))
    raw = _chunks(len(idx), chunk_size(s0.cfg, mxs[0], len(idx)), arrays,
                  lambda i, a, b, c: call(jnp.asarray(i), n_steps, *(jnp.asarray(x, dt) for x in (a, b, c))))
    cuts = np.cumsum(sizes)[:-1]
    return [dict(zip(raw, parts)) for parts in zip(*(np.split(v, cuts) for v in raw.values()))]
