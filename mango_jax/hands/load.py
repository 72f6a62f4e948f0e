"""Loading converted hands (host side): the ``Hand`` record, its MuJoCo model and MjSpec.

Converted hands are found by name in the hands root: the ``root`` argument, else ``$MANGO_HANDS``,
else ``./hands_mjcf`` (the committed ones, relative to the working directory); or by folder path.
"""
from __future__ import annotations

import dataclasses
import functools
import json
import os
from pathlib import Path

import mujoco
import numpy as np

from mango_jax import assets
from mango_jax.hands import kinematics
from mango_jax.hands.mjcf import CONVERTED_MESH_DIR, FORMAT_VERSION, VISUAL_GROUP
from mango_jax.hands.urdf import HandError

HANDS_ENV = "MANGO_HANDS"
DEFAULT_HANDS = "hands_mjcf"


@dataclasses.dataclass(frozen=True, eq=False)
class Hand:
    """A converted hand, host side. Arrays used under jit are ``mjx_model`` and ``keypoints``.

    Attributes:
      nq: Q = 6 + number of hand joints; q is the model's qpos.
      q_lower, q_upper: [Q] float32 sampling bounds (wrist translation +-bound, rotations +-pi).
      joint_names: [Q] wrist joints then hand joints, in qpos order.
      keypoints: kinematics.Keypoints with K entries.
      body_graph: [nbody, nbody] int32 graph distance between bodies of the kinematic tree.
    """
    name: str
    path: Path
    meta: dict
    mj_model: mujoco.MjModel
    joint_names: tuple[str, ...]
    q_lower: np.ndarray
    q_upper: np.ndarray
    keypoints: kinematics.Keypoints
    body_graph: np.ndarray
    mimic: tuple[tuple[int, int, float, float], ...]   # (qpos index, leader qpos index, mult, off)

    @property
    def nq(self) -> int:
        return len(self.joint_names)

    @property
    def n_joints(self) -> int:
        return self.nq - 6

    @functools.cached_property
    def mjx_model(self):
        import jax
        from mujoco import mjx
        # this process's device: put_model's default, jax.devices()[0], is process 0's in a
        # multi-process run (jax.distributed)
        return mjx.put_model(self.mj_model, device=jax.local_devices()[0])

    def spec(self, visual: bool = False) -> mujoco.MjSpec:
        """The hand's MjSpec; with ``visual=True`` the visual meshes are kept (needs assets)."""
        return load_spec(self.path, visual=visual)


def hands_root(root: str | os.PathLike | None = None) -> Path:
    """The folder of converted hands: ``root``, else ``$MANGO_HANDS``, else ``./hands_mjcf``."""
    if root is None:
        root = os.environ.get(HANDS_ENV) or Path.cwd() / DEFAULT_HANDS
    return Path(root).expanduser().resolve()


def list_hands(root: str | os.PathLike | None = None) -> list[str]:
    """Names of the converted hands in the hands root (:func:`hands_root`), sorted."""
    root = hands_root(root)
    return sorted(p.name for p in root.iterdir() if (p / "hand.xml").is_file()) if root.is_dir() else []


def urdf_dir(path: Path, meta: dict) -> Path:
    """Folder of the hand's URDF: via the asset root if it has the hand, else the stored path."""
    try:
        return assets.hand_urdf(path.name).parent
    except (assets.AssetError, FileNotFoundError):
        urdf = Path(meta["urdf"])
        return (urdf if urdf.is_absolute() else assets.asset_root() / urdf).parent


def load_spec(path: Path, visual: bool = False) -> mujoco.MjSpec:
    meta = json.loads((path / "hand.json").read_text())
    spec = mujoco.MjSpec.from_file(str(path / "hand.xml")) if visual else None
    if visual:
        spec.meshdir = str(urdf_dir(path, meta))
        # Meshes converted into the hand folder (formats MuJoCo cannot read, hands.mjcf.mujoco_mesh)
        # are found there, wherever the URDF folder now lies.
        conv = meta.get("converted_meshes", {})
        for m in spec.meshes:
            if m.name in conv:
                m.file = str((path / CONVERTED_MESH_DIR / conv[m.name]).resolve())
        return spec
    # Without visuals: drop mesh geoms and assets so no mesh file is read (FK, MJX, simulation).
    text = (path / "hand.xml").read_text()
    spec = mujoco.MjSpec.from_string(_strip_visual_xml(text))
    return spec


def _strip_visual_xml(text: str) -> str:
    import xml.etree.ElementTree as ET
    root = ET.fromstring(text)
    for parent in root.iter():
        for child in list(parent):
            if child.tag == "geom" and child.get("group") == str(VISUAL_GROUP):
                parent.remove(child)
            elif parent.tag == "asset" and child.tag == "mesh":
                parent.remove(child)
    comp = root.find("compiler")
    if comp is not None and "meshdir" in comp.attrib:
        del comp.attrib["meshdir"]
    return ET.tostring(root, encoding="unicode")


def load_hand(name: str | os.PathLike, root: str | os.PathLike | None = None) -> Hand:
    """Load a converted hand by name (``<hands root>/<name>``, see :func:`hands_root`) or by
    folder path. The same folder always gives the same Hand object (its MJX model and the
    compilations keyed on it are shared)."""
    name = os.fspath(name)
    path = Path(name) if os.sep in name else hands_root(root) / name
    if not (path / "hand.xml").is_file():
        where = Path(name).parent if os.sep in name else hands_root(root)
        raise HandError(f"unknown hand {name!r}: {path / 'hand.xml'} does not exist; known hands in "
                        f"{where}: {list_hands(where)}; convert a URDF with `python -m mango_jax "
                        f"hands convert URDF --out DIR`, or point ${HANDS_ENV} at a hands folder")
    return _load_hand(path.resolve())


@functools.lru_cache(maxsize=None)
def _load_hand(path: Path) -> Hand:
    meta = json.loads((path / "hand.json").read_text())
    if meta.get("format_version") != FORMAT_VERSION:
        raise HandError(f"{path} was written by another converter version; run `make hands`")
    model = load_spec(path).compile()
    kp = np.load(path / "keypoints.npz")
    names = tuple(meta["wrist_joints"] + meta["joints"])
    b = meta["wrist_translation_bound"]
    lower = np.array([-b] * 3 + [-np.pi] * 3 + meta["joint_lower"], np.float32)
    upper = np.array([b] * 3 + [np.pi] * 3 + meta["joint_upper"], np.float32)
    mimic = tuple((names.index(j), names.index(m[0]), m[1], m[2]) for j, m in meta["mimic"].items())
    return Hand(name=path.name, path=path, meta=meta, mj_model=model, joint_names=names,
                q_lower=lower, q_upper=upper,
                keypoints=kinematics.Keypoints(local=kp["local"], normal=kp["normal"],
                                               body=kp["body"]),
                body_graph=np.asarray(meta["body_graph"], np.int32), mimic=mimic)


def contact_prior(hand: Hand) -> np.ndarray | None:
    """Per-keypoint contact prior c [K] in [0, 1] (graspdata stage), or None if not made yet."""
    p = hand.path / "contact_prior.npy"
    return np.load(p).astype(np.float32) if p.is_file() else None


def check_q(hand: Hand, q, name: str = "q") -> np.ndarray:
    """Validate a host-side q [..., Q]: shape, finiteness, joint limits. Returns float32 array."""
    q = np.asarray(q, np.float32)
    if q.shape[-1:] != (hand.nq,):
        raise ValueError(f"{name} for hand {hand.name!r} must have shape [..., {hand.nq}] "
                         f"(6 wrist + {hand.n_joints} joints), got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError(f"{name} contains NaN or inf at indices {np.argwhere(~np.isfinite(q))[:5].tolist()}")
    j = q[..., 6:]
    lo, hi = hand.q_lower[6:] - 1e-4, hand.q_upper[6:] + 1e-4
    bad = (j < lo) | (j > hi)
    if np.any(bad):
        flat = j.reshape(-1, j.shape[-1])
        rows = np.flatnonzero(bad.reshape(flat.shape).any(-1))
        r = int(rows[0])
        k = int(np.flatnonzero(bad.reshape(flat.shape)[r])[0])
        where = f"row {r}" if q.ndim > 1 else "q"
        if q.ndim > 2:
            where += f" (index {np.unravel_index(r, q.shape[:-1])})"
        joint = hand.joint_names[6 + k]
        followers = {hand.joint_names[i] for i, *_ in hand.mimic}
        why = (" (a mimic follower: its leader's value carries it out of its own limits)"
               if joint in followers else "")
        raise ValueError(
            f"{name}: {where}: joint {joint!r} (qpos index {6 + k}) = {flat[r, k]:.4f} outside its "
            f"limits [{hand.q_lower[6 + k]:.4f}, {hand.q_upper[6 + k]:.4f}]{why}; {len(rows)} of "
            f"{len(flat)} rows are outside the feasible set. Project q onto it with "
            "mango_jax.hands.handmodel.project_q(hand_model(hand), q) (clipping each joint on its "
            "own breaks the mimic coupling), or draw q with hands.kinematics.sample_q")
    return q
