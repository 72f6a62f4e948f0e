"""URDF -> MJCF conversion of a hand and its keypoints (host side, run once per hand).

A converted hand is a folder ``<hands root>/<hand>/`` (the committed ones: ``hands_mjcf/``):

* ``hand.xml``   MJCF built with ``mujoco.MjSpec``. The URDF root link is mounted on six virtual
  joints (slides x, y, z, then hinges about x, y, z, i.e. intrinsic XYZ Euler angles), so a grasp
  ``q = (wrist translation [3], wrist rotation [3], joint angles [J])`` is exactly the model's qpos.
  Links joined by fixed joints are merged into one body (inertias combined). Visual meshes are
  group-2 geoms that do not collide (meshes read from the URDF's folder; a format MuJoCo cannot
  decode, e.g. .glb/.gltf/.dae/.ply, is converted once to binary STL under ``meshes/<content
  hash>.stl`` in the hand's folder, see :func:`mujoco_mesh`); collision is one fitted
  primitive per link (group 3) that collides with objects only (contype 2 / conaffinity 1, so no
  hand-hand pairs).
* ``hand.json``  joint order, limits, link -> body table, kinematic graph, fit fidelity, repairs.
* ``keypoints.npz``  K surface keypoints (farthest point sampling over the link surfaces at the
  canonical pose): body index, body-frame position and normal.

Mimic joints are kept as joints tied to their leader by an equality constraint; they occupy a
qpos slot, and :func:`mango_jax.hands.kinematics.sample_q` sets them from their leader.
"""
from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import logging
import os
from pathlib import Path

import mujoco
import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from mango_jax import assets
from mango_jax.assets.fileio import atomic_path, atomic_write
from mango_jax.hands import collision
from mango_jax.hands.urdf import MOVING, HandError, Tree, link_surface, read_urdf

log = logging.getLogger(__name__)

FORMAT_VERSION = 1
WRIST_JOINTS = ("wrist_tx", "wrist_ty", "wrist_tz", "wrist_rx", "wrist_ry", "wrist_rz")
VISUAL_GROUP, COLLISION_GROUP = 2, 3
# Collision bits: hand geoms collide with object geoms only (see module docstring).
HAND_CONTYPE, HAND_CONAFFINITY = 2, 1
# Mesh formats MuJoCo's compiler decodes itself; every other one trimesh reads is converted.
MUJOCO_MESH_FORMATS = (".stl", ".obj", ".msh")
CONVERTED_MESH_DIR = "meshes"


@dataclasses.dataclass(frozen=True)
class ConvertConfig:
    n_keypoints: int = 256             # N in the paper
    n_surface_samples: int = 20000     # dense samples that farthest point sampling chooses from
    seed: int = 0
    wrist_translation_bound: float = 0.5  # metres; bounds used for sampling wrist poses
    min_mass: float = 1e-4             # kg; MuJoCo rejects massless moving bodies
    fit: collision.FitConfig = collision.FitConfig()


# ----------------------------------------------------------------------------- conversion

def file_hash(path: str | os.PathLike, n: int = 16) -> str:
    """The first ``n`` hex digits of the SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()[:n]


def mujoco_mesh(path: str | os.PathLike, cache_dir: str | os.PathLike) -> Path:
    """A mesh file MuJoCo can read for the mesh at ``path``: the file itself when MuJoCo decodes
    its format, else a binary STL ``cache_dir/<content hash>.stl`` written once (later calls with
    the same bytes reuse it). Scene-graph formats (glb, gltf, dae) are flattened into one mesh with
    their node transforms applied, as :func:`mango_jax.hands.urdf.geometry_mesh` reads them, so
    the visual mesh and the keypoints/collision fits see the same surface."""
    path = Path(path)
    if path.suffix.lower() in MUJOCO_MESH_FORMATS:
        return path
    out = Path(cache_dir) / f"{file_hash(path)}.stl"
    if out.is_file():
        return out
    try:
        m = trimesh.load(str(path), force="mesh", process=False)
    except Exception as e:
        raise HandError(f"mesh {path} does not load with trimesh ({type(e).__name__}: {e}); export "
                        "it as .stl or .obj") from e
    if not isinstance(m, trimesh.Trimesh) or len(m.faces) == 0:
        raise HandError(f"mesh {path} has no triangles; replace the file")
    with atomic_path(out) as tmp:
        m.export(tmp, file_type="stl")
    log.info("mesh %s converted to %s", path, out)
    return out


def _tf(pos=None, rot=None) -> np.ndarray:
    t = np.eye(4)
    if rot is not None:
        t[:3, :3] = rot
    if pos is not None:
        t[:3, 3] = pos
    return t


def _quat(rot: np.ndarray) -> np.ndarray:
    x, y, z, w = Rotation.from_matrix(rot).as_quat()
    q = np.array([w, x, y, z])
    return q if q[0] >= 0 else -q


def _r(a, n=9):
    """Round for deterministic, diff-friendly MJCF text."""
    return np.round(np.asarray(a, float), n) + 0.0


def _combine_inertia(parts):
    """Combine (mass, com [3], inertia about com [3,3]) in one frame (parallel axis theorem)."""
    m = sum(p[0] for p in parts)
    com = sum(p[0] * p[1] for p in parts) / m
    inertia = np.zeros((3, 3))
    for mi, ci, ii in parts:
        d = ci - com
        inertia += ii + mi * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
    return m, com, inertia


def _repair_inertia(name, mass, inertia, surface, cfg, repairs):
    """Return (mass, eigvals [3], rot [3,3]) MuJoCo accepts, logging what was changed."""
    if mass is None or not np.isfinite(mass) or mass < cfg.min_mass:
        repairs.append(f"{name}: mass {mass} below {cfg.min_mass} kg, set to {cfg.min_mass}")
        mass = cfg.min_mass
    ok = inertia is not None and np.all(np.isfinite(inertia))
    if ok:
        inertia = 0.5 * (inertia + inertia.T)
        ev, vec = np.linalg.eigh(inertia)
        ok = ev.min() > 0 and ev[0] + ev[1] >= ev[2] * (1 - 1e-9)
    if not ok:
        # Replace by the inertia of a solid box of the link's extents and mass.
        ext = surface.extents if surface is not None else np.full(3, 0.02)
        ext = np.maximum(ext, 1e-3)
        ev = mass / 12.0 * np.array([ext[1]**2 + ext[2]**2, ext[0]**2 + ext[2]**2,
                                     ext[0]**2 + ext[1]**2])
        vec = np.eye(3)
        repairs.append(f"{name}: inertia invalid for MuJoCo (non-positive or violating the "
                       "triangle inequality), replaced by a solid box of the link's extents")
    if np.linalg.det(vec) < 0:
        vec[:, 2] *= -1
    return mass, np.maximum(ev, 1e-12), vec


def build_spec(tree: Tree, mjcf_dir: Path, cfg: ConvertConfig = ConvertConfig()):
    """Build the MjSpec of a hand. Returns (spec, meta dict)."""
    spec = mujoco.MjSpec()
    spec.modelname = tree.name or tree.path.stem
    spec.compiler.degree = False
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.meshdir = os.path.relpath(tree.path.parent.resolve(), mjcf_dir.resolve())
    repairs: list[str] = []

    # Assign every link to a body: a moving joint starts a body, a fixed one merges into its parent.
    # Bodies are named after their link, except that MuJoCo reserves the name 'world'.
    bname = lambda n: f"{n}_link" if n == "world" else n
    body_of = {tree.root: tree.root}
    t_body_link = {tree.root: np.eye(4)}
    body_parent = {tree.root: None}
    body_joint = {}
    for j in tree.joints:
        if j.type in MOVING:
            body_of[j.child] = j.child
            t_body_link[j.child] = np.eye(4)
            body_parent[j.child] = body_of[j.parent]
            body_joint[j.child] = j
        else:
            body_of[j.child] = body_of[j.parent]
            t_body_link[j.child] = t_body_link[j.parent] @ j.origin

    surfaces = {n: link_surface(l) for n, l in tree.links.items()}
    bodies = [tree.root] + [j.child for j in tree.joints if j.type in MOVING]
    specs = {}
    wrist = spec.worldbody.add_body(name=bname(tree.root))
    for k, name in enumerate(WRIST_JOINTS):
        axis = np.eye(3)[k % 3]
        wrist.add_joint(name=name, type=(mujoco.mjtJoint.mjJNT_SLIDE if k < 3 else
                                         mujoco.mjtJoint.mjJNT_HINGE),
                        axis=axis, limited=mujoco.mjtLimited.mjLIMITED_FALSE)
    specs[tree.root] = wrist
    for name in bodies[1:]:
        j = body_joint[name]
        parent = body_of[j.parent]
        t = t_body_link[j.parent] @ j.origin
        b = specs[parent].add_body(name=bname(name), pos=_r(t[:3, 3]), quat=_r(_quat(t[:3, :3])))
        b.add_joint(name=j.name, axis=_r(j.axis), range=_r([j.lower, j.upper]),
                    type=(mujoco.mjtJoint.mjJNT_SLIDE if j.type == "prismatic"
                          else mujoco.mjtJoint.mjJNT_HINGE),
                    limited=(mujoco.mjtLimited.mjLIMITED_TRUE if j.type != "continuous"
                             else mujoco.mjtLimited.mjLIMITED_FALSE))
        specs[name] = b

    # Inertials, merged per body.
    for body in bodies:
        parts = []
        members = [n for n in tree.links if body_of.get(n) == body]
        for n in members:
            l = tree.links[n]
            if l.mass is None or l.mass <= 0:
                continue
            t = t_body_link[n]
            inertia = l.inertia if l.inertia is not None else np.zeros((3, 3))
            parts.append((l.mass, t[:3, :3] @ l.com + t[:3, 3], t[:3, :3] @ inertia @ t[:3, :3].T))
        if parts:
            m, com, inertia = _combine_inertia(parts)
        else:
            m, com, inertia = None, np.zeros(3), None
        surf = [surfaces[n].copy().apply_transform(t_body_link[n]) for n in members
                if surfaces[n] is not None]
        surf = trimesh.util.concatenate(surf) if surf else None
        if m is None and surf is not None:
            com = surf.centroid
        m, ev, vec = _repair_inertia(body, m, inertia, surf, cfg, repairs)
        b = specs[body]
        b.explicitinertial = True
        b.mass, b.ipos, b.iquat, b.inertia = float(_r(m)), _r(com), _r(_quat(vec)), _r(ev, 12)

    # Visual geoms (meshes from the URDF folder) and one fitted collision primitive per link.
    mesh_names: dict[tuple, str] = {}
    converted: dict[str, str] = {}     # mesh asset name -> file name under CONVERTED_MESH_DIR
    fits = {}
    for n in tree.links:
        if n not in body_of:
            continue
        link, body, t = tree.links[n], specs[body_of[n]], t_body_link[n]
        for i, g in enumerate(link.visuals):
            tg = t @ g.origin
            kw = dict(name=f"{n}_visual{i}", pos=_r(tg[:3, 3]), quat=_r(_quat(tg[:3, :3])),
                      group=VISUAL_GROUP, contype=0, conaffinity=0, rgba=[0.75, 0.75, 0.8, 1])
            if g.kind == "mesh":
                key = (g.rel_path, tuple(_r(g.scale)))
                if key not in mesh_names:
                    mesh_names[key] = f"mesh{len(mesh_names)}_{Path(g.rel_path).stem}"
                    src = mujoco_mesh(g.path, mjcf_dir / CONVERTED_MESH_DIR)
                    rel = g.rel_path
                    if src != g.path:
                        # Relative to meshdir (the URDF folder), so hand.xml loads as written;
                        # load_spec re-anchors it in the hand folder should the two move apart.
                        rel = os.path.relpath(src.resolve(), tree.path.parent.resolve())
                        converted[mesh_names[key]] = src.name
                    spec.add_mesh(name=mesh_names[key], file=rel, scale=_r(g.scale))
                body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh_names[key], **kw)
            elif g.kind == "box":
                body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=_r(g.size / 2), **kw)
            elif g.kind == "cylinder":
                body.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                              size=_r([g.size[0], g.size[1] / 2, 0]), **kw)
            else:
                body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=_r([g.size[0], 0, 0]), **kw)
        if surfaces[n] is None:
            continue
        p = collision.fit_primitive(surfaces[n], cfg.fit)
        fits[n] = p
        tp = t @ _tf(p.pos, Rotation.from_quat(np.roll(p.quat, -1)).as_matrix())
        body.add_geom(name=f"{n}_collision", type=getattr(mujoco.mjtGeom, f"mjGEOM_{p.kind.upper()}"),
                      size=_r(p.size), pos=_r(tp[:3, 3]), quat=_r(_quat(tp[:3, :3])),
                      group=COLLISION_GROUP, contype=HAND_CONTYPE, conaffinity=HAND_CONAFFINITY,
                      rgba=[0.2, 0.6, 0.9, 0.5])

    for j in tree.joints:
        if j.mimic:
            leader, mult, off = j.mimic
            spec.add_equality(type=mujoco.mjtEq.mjEQ_JOINT, name1=j.name, name2=leader,
                              objtype=mujoco.mjtObj.mjOBJ_JOINT, data=[off, mult] + [0] * 10)
    for r in repairs:
        log.info("inertia repair: %s", r)

    moving = [j for j in tree.joints if j.type in MOVING]
    qpos_joints = [j.name for j in moving]
    actuated = [n for n in qpos_joints if not next(j for j in moving if j.name == n).mimic]
    if list(tree.actuated) != actuated:
        log.info("joint order: MuJoCo's depth-first order %s differs from the URDF's %s",
                 actuated, list(tree.actuated))
    meta = dict(
        format_version=FORMAT_VERSION,
        name=mjcf_dir.name,
        urdf=_urdf_ref(tree.path),
        wrist_joints=list(WRIST_JOINTS),
        joints=qpos_joints,
        urdf_actuated_joints=list(tree.actuated),
        mimic={j.name: list(j.mimic) for j in moving if j.mimic},
        joint_lower=[j.lower for j in moving],
        joint_upper=[j.upper for j in moving],
        wrist_translation_bound=cfg.wrist_translation_bound,
        bodies=[bname(b) for b in bodies],
        links={n: dict(body=bname(body_of[n]), pos=_r(t_body_link[n][:3, 3]).tolist(),
                       quat=_r(_quat(t_body_link[n][:3, :3])).tolist())
               for n in tree.links if n in body_of},
        collision={n: dict(kind=p.kind, mean_dist_mm=round(p.mean_dist_mm, 3),
                           p95_dist_mm=round(p.p95_dist_mm, 3)) for n, p in fits.items()},
        repairs=repairs,
    )
    if converted:   # only hands with meshes MuJoCo cannot read (committed hands stay byte-identical)
        meta["converted_meshes"] = converted
    return spec, meta


def _urdf_ref(path: Path) -> str:
    """The URDF's path relative to the asset root when it lies there (location independent)."""
    try:
        return str(path.resolve().relative_to(assets.asset_root().resolve()))
    except (ValueError, assets.AssetError):
        return str(path.resolve())


def body_graph(parent: np.ndarray) -> np.ndarray:
    """Graph distance in the kinematic tree between bodies. parent [nbody] -> [nbody, nbody]."""
    n = len(parent)
    adj = [[] for _ in range(n)]
    for b in range(1, n):
        adj[b].append(int(parent[b]))
        adj[int(parent[b])].append(b)
    dist = np.full((n, n), -1, np.int32)
    for s in range(n):
        dist[s, s] = 0
        frontier = [s]
        while frontier:
            nxt = []
            for u in frontier:
                for v in adj[u]:
                    if dist[s, v] < 0:
                        dist[s, v] = dist[s, u] + 1
                        nxt.append(v)
            frontier = nxt
    return dist


def farthest_point_sampling(points: np.ndarray, k: int) -> np.ndarray:
    """Indices [k] of a farthest point sample of points [n,3], starting farthest from the mean."""
    if len(points) < k:
        raise ValueError(f"need at least {k} points for farthest point sampling, got {len(points)}")
    idx = np.empty(k, np.int64)
    idx[0] = int(np.argmax(np.linalg.norm(points - points.mean(0), axis=1)))
    d = np.linalg.norm(points - points[idx[0]], axis=1)
    for i in range(1, k):
        idx[i] = int(np.argmax(d))
        d = np.minimum(d, np.linalg.norm(points - points[idx[i]], axis=1))
    return idx


def sample_keypoints(model: mujoco.MjModel, tree: Tree, meta: dict, cfg: ConvertConfig):
    """Keypoints by FPS over the link surfaces at the canonical pose (joints at 0 within limits).

    Returns dict(local [K,3], normal [K,3], body [K] int32) in body frames.
    """
    data = mujoco.MjData(model)
    data.qpos[:] = canonical_qpos(model)
    mujoco.mj_kinematics(model, data)
    allowed = set(keypoint_bodies(model.body_parentid))
    verts, faces, face_body, off = [], [], [], 0
    for n, info in meta["links"].items():
        surf = link_surface(tree.links[n])
        b = model.body(info["body"]).id
        if surf is None or b not in allowed:
            continue
        t_body_link = _tf(info["pos"], Rotation.from_quat(np.roll(info["quat"], -1)).as_matrix())
        t_world_body = _tf(data.xpos[b], data.xmat[b].reshape(3, 3))
        m = surf.copy().apply_transform(t_world_body @ t_body_link)
        verts.append(m.vertices)
        faces.append(m.faces + off)
        face_body.append(np.full(len(m.faces), b))
        off += len(m.vertices)
    if not verts:
        raise HandError(f"no link of {tree.path} has visual or collision geometry to place "
                        "keypoints on; add link meshes")
    mesh = trimesh.Trimesh(np.concatenate(verts), np.concatenate(faces), process=False)
    face_body = np.concatenate(face_body)
    pts, fid = trimesh.sample.sample_surface(mesh, cfg.n_surface_samples, seed=cfg.seed)
    sel = farthest_point_sampling(pts, cfg.n_keypoints)
    body = face_body[fid[sel]].astype(np.int32)
    normal_w = mesh.face_normals[fid[sel]]
    rot = data.xmat[body].reshape(-1, 3, 3)
    local = np.einsum("kji,kj->ki", rot, pts[sel] - data.xpos[body])
    normal = np.einsum("kji,kj->ki", rot, normal_w)
    return dict(local=local.astype(np.float32), normal=normal.astype(np.float32), body=body)


def keypoint_bodies(parent: np.ndarray) -> list[int]:
    """Bodies that carry keypoints: the first body where the kinematic tree branches (the palm)
    and everything below it. Bodies before it (a forearm or wrist chain carried by the URDF) are
    arm, not hand: area-uniform sampling would otherwise spend most keypoints on a large forearm.
    A tree that never branches keeps every body. parent [nbody] (body 0 = world).
    """
    n = len(parent)
    children = [[c for c in range(1, n) if parent[c] == b] for b in range(n)]
    b = 1
    while len(children[b]) == 1:
        b = children[b][0]
    if not children[b]:  # a single chain
        return list(range(1, n))
    keep, stack = [], [b]
    while stack:
        u = stack.pop()
        keep.append(u)
        stack += children[u]
    return sorted(keep)


def canonical_qpos(model: mujoco.MjModel) -> np.ndarray:
    """Wrist at identity, every joint at 0 clipped into its range."""
    q = np.zeros(model.nq)
    lim = model.jnt_limited.astype(bool)
    q[lim] = np.clip(0.0, model.jnt_range[lim, 0], model.jnt_range[lim, 1])
    return q


def convert(urdf_path: str | os.PathLike, out_dir: str | os.PathLike,
            cfg: ConvertConfig = ConvertConfig()) -> Path:
    """Convert a hand URDF into ``out_dir`` (hand.xml, hand.json, keypoints.npz)."""
    out_dir = Path(out_dir)
    tree = read_urdf(urdf_path)
    spec, meta = build_spec(tree, out_dir, cfg)
    rel_meshdir, spec.meshdir = spec.meshdir, str(tree.path.parent.resolve())
    try:
        model = spec.compile()
    except Exception as e:
        raise HandError(f"MuJoCo rejected the model built from {urdf_path}: {e}") from e
    xml = _set_meshdir(spec.to_xml(), rel_meshdir)  # the written file stays relocatable
    kp = sample_keypoints(model, tree, meta, cfg)
    parent = model.body_parentid.copy()
    meta["body_graph"] = body_graph(parent).tolist()
    meta["n_keypoints"] = cfg.n_keypoints
    meta["keypoint_bodies"] = [model.body(b).name for b in keypoint_bodies(parent)]
    buf = io.BytesIO()
    np.savez(buf, **kp)
    atomic_write(out_dir / "keypoints.npz", buf.getvalue())
    atomic_write(out_dir / "hand.json", (json.dumps(meta, indent=1) + "\n").encode())
    atomic_write(out_dir / "hand.xml", xml.encode())
    return out_dir


def _set_meshdir(text: str, meshdir: str) -> str:
    import xml.etree.ElementTree as ET
    root = ET.fromstring(text)
    root.find("compiler").set("meshdir", meshdir)
    return ET.tostring(root, encoding="unicode") + "\n"


def convert_all(out_root: str | os.PathLike, names: list[str] | None = None,
                cfg: ConvertConfig = ConvertConfig()) -> list[Path]:
    """Convert ``names`` (default: every hand under the asset root) into ``out_root/<hand>/``."""
    names = names or assets.list_hands()
    done = []
    for n in names:
        out = convert(assets.hand_urdf(n), Path(out_root) / n, cfg)
        print(f"converted {n} -> {out}", flush=True)
        done.append(out)
    return done
