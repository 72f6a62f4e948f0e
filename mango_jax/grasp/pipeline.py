"""The ``mango grasp`` pipeline (host side): inputs resolved and cached, grasps synthesised with
the released field model, judged by the simulation test, written for other tools.

Outputs in ``out``:

* ``grasps.npz``: ``q`` [n, Q] (the hand model's qpos: 6 wrist + J joints), ``joint_names`` [Q],
  ``urdf_joint_names`` [J] and ``urdf_joint_values`` [n, J] (the URDF's moving joints, mimic
  followers included, radians or metres), ``root_pose`` [n, 4, 4] (the URDF root link's pose in
  the object's mesh frame), ``success`` [n] bool, ``displacement`` [n] (m) and ``seed``.
* ``scenes/grasp_###.xml``: hand (visual meshes and collision primitives) + object, with keyframe
  ``grasp`` holding the grasp (``mj_resetDataKeyframe(m, d, 0)``); meshes in ``scenes/meshes``.
* ``grasps.png``: a picture grid of the judged scenes, each grasp titled holds/fails.
* ``summary.json``: inputs, n, success rate, times, versions, cache paths.

Caches (``$MANGO_CACHE``, else ``<out>/cache``): ``hands/<stem>-<hash>/`` a converted URDF keyed by
the URDF's and its meshes' bytes and the converter's version and config; ``gaussians/<stem>-<hash>
.npz`` an object's fit keyed by its mesh and the fit config; ``meshes/<hash>.stl`` object meshes in
formats the object loader does not read, converted.
"""
from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import os
import platform
import shutil
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

from mango_jax.assets.fileio import atomic_write, ensure_writable

CACHE_ENV = "MANGO_CACHE"
MAX_PICTURES = 16


class GraspError(ValueError):
    """An input of ``mango grasp`` cannot be used; the message names it and the fix."""


def _say(msg: str) -> None:
    print(f"[grasp] {msg}", file=sys.stderr, flush=True)


def cache_root(out: str | os.PathLike) -> Path:
    """``$MANGO_CACHE``, else ``<out>/cache``."""
    env = os.environ.get(CACHE_ENV)
    return Path(env).expanduser() if env else Path(out) / "cache"


def _sha(*parts: bytes) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(hashlib.sha256(p).digest())   # length-safe concatenation
    return h.hexdigest()


# ----------------------------------------------------------------------------- the hand

def urdf_key(urdf: Path) -> str:
    """Content hash of a URDF, every mesh it references, and the converter's version and config."""
    from mango_jax.hands import mjcf
    from mango_jax.hands.urdf import read_urdf
    tree = read_urdf(urdf)
    meshes = sorted({str(g.path) for l in tree.links.values() for g in (*l.visuals, *l.collisions)
                     if g.path is not None})
    parts = [urdf.read_bytes(), str(mjcf.FORMAT_VERSION).encode(), repr(mjcf.ConvertConfig()).encode()]
    for m in meshes:
        parts += [os.path.relpath(m, urdf.parent).encode(), Path(m).read_bytes()]
    return _sha(*parts)


def _find_urdf(spec: str) -> Path | None:
    """The URDF that ``spec`` names (a .urdf path or a folder with exactly one), None for a name."""
    p = Path(spec).expanduser()
    if p.suffix.lower() == ".urdf":
        if not p.is_file():
            raise GraspError(f"--hand {spec!r}: the URDF {p} does not exist; pass an existing file")
        return p.resolve()
    if p.is_dir():
        urdfs = sorted(p.glob("*.urdf"))
        if len(urdfs) != 1:
            raise GraspError(f"--hand {spec!r}: the folder has {len(urdfs)} URDF files "
                             f"({', '.join(u.name for u in urdfs) or 'none'}); pass the URDF's path")
        return urdfs[0].resolve()
    if os.sep in spec or p.suffix:
        raise GraspError(f"--hand {spec!r}: no such URDF file or folder; pass a hand name, a .urdf "
                         "path or a folder holding one URDF")
    return None


def resolve_hand(spec: str, cache: Path):
    """A converted Hand for ``spec``: a converted hand's name or folder, a URDF path, or a folder
    with one URDF (converted into ``cache/hands`` unless already there). Returns (Hand, info)."""
    from mango_jax import hands
    p = Path(spec).expanduser()
    if p.is_dir() and (p / "hand.xml").is_file():
        return hands.load_hand(str(p.resolve())), dict(source="converted folder", path=str(p.resolve()))
    urdf = _find_urdf(spec)
    if urdf is None:
        try:
            hand = hands.load_hand(spec)
        except hands.HandError as e:
            raise GraspError(f"--hand {spec!r}: {e}; or pass a URDF path") from None
        return hand, dict(source="converted hand", path=str(hand.path))
    key = urdf_key(urdf)
    folder = cache / "hands" / f"{urdf.stem}-{key[:12]}"
    if (folder / "hand.xml").is_file():       # hand.xml is written last: its presence marks done
        _say(f"hand {urdf.name}: converted before ({folder})")
    else:
        _say(f"hand {urdf.name}: converting into {folder}")
        hands.convert(urdf, folder)
    return hands.load_hand(str(folder.resolve())), dict(source="urdf", urdf=str(urdf), path=str(folder),
                                                        content_hash=key)


# ----------------------------------------------------------------------------- the object

def _object_mesh_path(spec: str, cache: Path) -> Path | None:
    """The mesh file ``spec`` names, converted to STL when the object loader cannot read its
    format; None for a benchmark name."""
    from mango_jax.hands.mjcf import mujoco_mesh
    from mango_jax.objects.mesh import _MESH_SUFFIXES
    p = Path(spec).expanduser()
    if not p.suffix:
        if "+" in spec:
            return None
        raise GraspError(f"--object {spec!r} is neither a mesh file nor a benchmark name "
                         "'dataset+name' (e.g. 'ycb+banana'); pass one of those")
    if not p.is_file():
        raise GraspError(f"--object {spec!r}: the mesh {p} does not exist; pass an existing mesh file")
    if p.suffix.lower() in _MESH_SUFFIXES:
        return p.resolve()
    try:
        return mujoco_mesh(p, cache / "meshes")
    except ValueError as e:
        raise GraspError(f"--object {spec!r}: {e}") from None


def resolve_object(spec: str, cache: Path, fit_cfg, n_primitives: int | None = None):
    """(ObjectMesh, PrimitiveSet [G], info) for a benchmark name or a mesh path; Gaussians are the
    committed fit for a benchmark name that has one, else fitted with ``fit_cfg`` (a gaussians
    FitConfig) once and cached by mesh content and config."""
    from mango_jax import api, fields, gaussians, objects
    from mango_jax.gaussians import config as gcfg, fit
    from mango_jax.gaussians.mesh import load_mesh
    path = _object_mesh_path(spec, cache)
    label = Path(spec).stem if path is not None else spec
    try:
        obj = objects.load_object(spec if path is None else path)
    except (ValueError, KeyError, FileNotFoundError) as e:
        raise GraspError(f"--object {spec!r}: {str(e).strip(chr(34))}") from None
    obj = dataclasses.replace(obj, name=label)
    if path is None:
        try:
            return obj, api.load_primitives(spec), dict(source="committed fit", name=spec)
        except FileNotFoundError:
            pass                                     # a benchmark object without a fit: fit it
    mi = load_mesh(spec if path is None else path)
    cfg_json = json.dumps(gcfg.to_dict(fit_cfg), sort_keys=True)
    key = _sha(mi.sha256.encode(), cfg_json.encode())
    npz = cache / "gaussians" / f"{label.replace('/', '_')}-{key[:12]}.npz"
    if npz.is_file():
        _say(f"object {label}: Gaussians fitted before ({npz})")
    else:
        _say(f"object {label}: fitting {fit_cfg.select.budget} Gaussians (config overrides: "
             "--config.KEY=VALUE) ...")
        t = time.perf_counter()
        prim = fit.fit_mesh(mi, fit_cfg)
        gaussians.save_npz(npz, prim, name=label, kind="gaussians",
                           meta=dict(mesh_sha256=mi.sha256, config=json.loads(cfg_json),
                                     mesh_source=gaussians.io.mesh_source(spec if path is None else path),
                                     seconds=time.perf_counter() - t))
        _say(f"object {label}: fitted in {time.perf_counter() - t:.1f} s -> {npz}")
    prims, _ = gaussians.load_npz(npz)
    return obj, fields.primitive_set(prims, label=str(npz), expect_g=n_primitives), dict(
        source="fitted", path=str(npz), mesh_sha256=mi.sha256)


# ----------------------------------------------------------------------------- outputs

def root_poses(hand, q: np.ndarray) -> np.ndarray:
    """The URDF root link's pose in the object frame per grasp: q [n, Q] -> [n, 4, 4]."""
    m = hand.mj_model
    d = mujoco.MjData(m)
    b = m.body(hand.meta["bodies"][0]).id
    out = np.tile(np.eye(4), (len(q), 1, 1))
    for i, qi in enumerate(q):
        d.qpos[:] = qi
        mujoco.mj_kinematics(m, d)
        out[i, :3, :3] = d.xmat[b].reshape(3, 3)
        out[i, :3, 3] = d.xpos[b]
    return out


def write_scenes(hand, obj, q: np.ndarray, folder: Path) -> list[Path]:
    """One MJCF per grasp: the hand with its visual meshes, the object fixed at its mesh frame, a
    keyframe ``grasp`` = q[i] (the object has no joint, so the keyframe is the hand's qpos).
    Gravity is off so that the hand stays put when the scene is stepped. q [n, Q]."""
    spec = hand.spec(visual=True)
    mesh_dir = folder / "meshes"
    mesh_dir.mkdir(parents=True, exist_ok=True)
    base = Path(spec.meshdir)
    for m in spec.meshes:
        src = Path(m.file) if os.path.isabs(m.file) else base / m.file
        dst = mesh_dir / f"{m.name}{src.suffix.lower()}"
        if not dst.is_file():
            shutil.copyfile(src, dst)
        m.file = dst.name
    spec.meshdir = str(mesh_dir.resolve())   # compiling needs it absolute; the files get "meshes"
    buf = io.BytesIO()
    obj.mesh.export(buf, file_type="stl")
    atomic_write(mesh_dir / "object.stl", buf.getvalue())
    spec.add_mesh(name="object", file="object.stl")
    from mango_jax.hands.mjcf import _set_meshdir
    from mango_jax.sim.config import OBJECT_CONAFFINITY, OBJECT_CONTYPE
    spec.worldbody.add_body(name="object").add_geom(
        name="object", type=mujoco.mjtGeom.mjGEOM_MESH, meshname="object", contype=OBJECT_CONTYPE,
        conaffinity=OBJECT_CONAFFINITY, rgba=[0.9, 0.6, 0.3, 1])
    spec.option.gravity = [0.0, 0.0, 0.0]
    key = spec.add_key(name="grasp", qpos=np.asarray(q[0], np.float64))
    spec.compile()
    paths = []
    for i, qi in enumerate(q):
        key.qpos = np.asarray(qi, np.float64)
        p = folder / f"grasp_{i:03d}.xml"
        # meshdir relative to the scene file, so the folder can be moved
        atomic_write(p, _set_meshdir(spec.to_xml(), "meshes"))
        paths.append(p)
    return paths


def picture_grid(scene, q: np.ndarray, success: np.ndarray, displacement: np.ndarray, path: Path) -> str:
    """The first MAX_PICTURES grasps in the judged scene (hand and object collision geometry; MuJoCo's
    renderer where GL works), each titled with its outcome. q [n, Q], success, displacement [n]."""
    from mango_jax import sim
    from mango_jax.assets.fileio import atomic_path
    k = min(len(q), MAX_PICTURES)
    qpos = np.concatenate([q[:k], np.tile([0, 0, 0, 1, 0, 0, 0.0], (k, 1))], 1)  # object at its origin
    titles = [f"#{i} {'holds' if ok else 'fails'} ({1e3 * d:.0f} mm)"
              for i, (ok, d) in enumerate(zip(success[:k], displacement[:k]))]
    with atomic_path(path) as tmp:
        return sim.render_poses(scene, qpos, titles, tmp, cols=min(k, 4))


def _versions() -> dict:
    import jax
    import mango_jax
    return dict(mango_jax=mango_jax.__version__, jax=jax.__version__, mujoco=mujoco.__version__,
                numpy=np.__version__, python=platform.python_version(), backend=jax.default_backend())


def run(hand: str, obj: str, n: int, out: str | os.PathLike, fit_cfg=None, seed: int = 0,
        backend: str = "auto", release: str | None = None, resolved_hand: tuple | None = None,
        restarts: int = 1) -> dict:
    """The whole pipeline; returns the summary (also written to ``out/summary.json``).
    ``resolved_hand``: :func:`resolve_hand`'s result for ``hand`` where the caller has it already.
    ``restarts``: starts per grasp, the lowest final energy kept (``RealiseConfig.restarts``)."""
    import jax
    from mango_jax import api, sim
    from mango_jax.gaussians import config as gcfg
    from mango_jax.hands import handmodel
    from mango_jax.optim import RealiseConfig
    from mango_jax.train import field as field_train
    if n < 1:
        raise GraspError(f"-n {n}: ask for at least one grasp")
    if restarts < 1:
        raise GraspError(f"--restarts {restarts}: use 1 (one start per grasp) or more")
    # both folders probed before any work (OutputPathError names the path and the fix)
    out = ensure_writable(out, "grasp output folder (--out)")
    cache = ensure_writable(cache_root(out), f"cache folder (${CACHE_ENV}, else <out>/cache)")
    fit_cfg = fit_cfg or (gcfg.default_config() if sim.default_backend() == "mjx" else gcfg.cpu_config())
    times = {}
    t = time.perf_counter()
    h, hand_info = resolved_hand or resolve_hand(hand, cache)
    times["hand"] = time.perf_counter() - t
    # A converted URDF's folder carries its content hash; name it after the URDF.
    hand_name = Path(hand_info["urdf"]).stem if "urdf" in hand_info else h.name
    _say(f"hand {hand_name}: {h.n_joints} joints, {len(h.mimic)} mimic")
    t = time.perf_counter()
    try:
        fm = field_train.load_release(release or field_train.RELEASE)
    except (FileNotFoundError, ValueError) as e:
        raise GraspError(f"field model: {e}") from None
    times["load_model"] = time.perf_counter() - t
    t = time.perf_counter()
    o, prims, obj_info = resolve_object(obj, cache, fit_cfg)
    times["object"] = time.perf_counter() - t

    _say(f"synthesising {n} grasps (the first call compiles) ...")
    t = time.perf_counter()
    hm = handmodel.hand_model(h)
    synth = jax.jit(api.synthesize, static_argnames=("n", "cfg"))
    rcfg = RealiseConfig(field=fm.cfg.fields, restarts=restarts)
    q, _ = synth(fm, hm, prims, jax.random.key(seed), n=n, cfg=rcfg)
    q = np.asarray(jax.block_until_ready(q), np.float32)
    times["synthesize"] = time.perf_counter() - t
    _say(f"simulation test ({sim.default_backend() if backend == 'auto' else backend}) ...")
    t = time.perf_counter()
    scene = sim.make_scene(h, o)
    res = sim.evaluate(scene, None, q, backend=backend)
    times["simulate"] = time.perf_counter() - t
    success = np.asarray(res.success, bool)
    _say(f"{int(success.sum())} of {n} grasps hold")

    t = time.perf_counter()
    buf = io.BytesIO()
    np.savez(buf, q=q, joint_names=np.asarray(h.joint_names),
             urdf_joint_names=np.asarray(h.meta["joints"]), urdf_joint_values=q[:, 6:],
             root_pose=root_poses(h, q), success=success,
             displacement=np.asarray(res.displacement, np.float32), seed=np.int64(seed))
    atomic_write(out / "grasps.npz", buf.getvalue())
    write_scenes(h, o, q, out / "scenes")
    renderer = picture_grid(scene, q, success, np.asarray(res.displacement), out / "grasps.png")
    times["write"] = time.perf_counter() - t
    summary = dict(hand=hand_name, hand_input=hand, hand_info=hand_info, object=o.name,
                   object_input=obj, object_info=obj_info, n=n, seed=seed, restarts=restarts,
                   n_success=int(success.sum()), success_rate=float(success.mean()),
                   backend=res.backend, release=str(release or field_train.RELEASE),
                   cache=str(cache), times_s={k: round(v, 3) for k, v in times.items()}, renderer=renderer,
                   versions=_versions(),
                   outputs=dict(grasps="grasps.npz", scenes="scenes/", picture="grasps.png"))
    atomic_write(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    _say(f"wrote {out}/grasps.npz, scenes/, grasps.png, summary.json")
    return summary
