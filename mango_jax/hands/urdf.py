"""Reading a hand URDF into a kinematic tree with resolved link meshes (yourdfpy parses).

Nothing here knows any particular hand: the tree, joint order, mimic relations and meshes all
come from the file.
"""
from __future__ import annotations

import dataclasses
import logging
import os
from pathlib import Path

import numpy as np
import trimesh
import yourdfpy

log = logging.getLogger(__name__)

MOVING = ("revolute", "continuous", "prismatic")


class HandError(ValueError):
    """A hand description cannot be used; the message names the input and the fix."""


@dataclasses.dataclass(frozen=True)
class Geometry:
    """One visual or collision element of a link, in the link frame."""
    kind: str                  # 'mesh' | 'box' | 'cylinder' | 'sphere'
    origin: np.ndarray         # [4,4] link <- element
    path: Path | None = None   # resolved mesh file
    rel_path: str | None = None  # mesh path relative to the URDF's folder (as MJCF meshdir sees it)
    scale: np.ndarray | None = None  # [3]
    size: np.ndarray | None = None   # box: full extents [3]; cylinder: (radius, length); sphere: (r,)


@dataclasses.dataclass(frozen=True)
class Link:
    name: str
    visuals: tuple[Geometry, ...]
    collisions: tuple[Geometry, ...]
    mass: float | None
    com: np.ndarray | None       # [3] link frame
    inertia: np.ndarray | None   # [3,3] about com, in link frame axes


@dataclasses.dataclass(frozen=True)
class Joint:
    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray         # [4,4] parent link <- child link at q = 0
    axis: np.ndarray           # [3] in the child frame
    lower: float
    upper: float
    effort: float | None
    mimic: tuple[str, float, float] | None  # (leader joint, multiplier, offset)


@dataclasses.dataclass(frozen=True)
class Tree:
    path: Path
    name: str
    root: str
    links: dict[str, Link]
    joints: tuple[Joint, ...]          # depth-first order from the root, children in file order
    actuated: tuple[str, ...]          # the URDF's actuated joints (file order, mimic excluded)


def _resolve_mesh(filename: str, urdf_dir: Path, link: str) -> tuple[Path, str]:
    """Resolve ``package://pkg/rel``, ``file://`` and relative mesh paths."""
    name = filename
    if name.startswith("file://"):
        name = name[len("file://"):]
    cands: list[Path] = []
    if name.startswith("package://"):
        pkg, _, rel = name[len("package://"):].partition("/")
        # The package folder is usually the URDF's folder or one of its ancestors.
        for base in [urdf_dir, *urdf_dir.parents]:
            if base.name == pkg:
                cands.append(base / rel)
        cands += [urdf_dir / rel, urdf_dir.parent / rel]
    elif os.path.isabs(name):
        cands.append(Path(name))
    else:
        cands.append(urdf_dir / name)
    for c in cands:
        if c.is_file():
            return c, os.path.relpath(c, urdf_dir)
    raise HandError(f"mesh {filename!r} of link {link!r} not found (tried: "
                    f"{', '.join(str(c) for c in cands)}); put the mesh there or fix the URDF path")


def _geometry(el, urdf_dir: Path, link: str) -> Geometry | None:
    g = el.geometry
    origin = np.asarray(el.origin if el.origin is not None else np.eye(4), float)
    if g.mesh is not None:
        path, rel = _resolve_mesh(g.mesh.filename, urdf_dir, link)
        scale = np.ones(3) if g.mesh.scale is None else np.broadcast_to(
            np.asarray(g.mesh.scale, float), (3,)).copy()
        return Geometry("mesh", origin, path=path, rel_path=rel, scale=scale)
    if g.box is not None:
        return Geometry("box", origin, size=np.asarray(g.box.size, float))
    if g.cylinder is not None:
        return Geometry("cylinder", origin, size=np.array([g.cylinder.radius, g.cylinder.length]))
    if g.sphere is not None:
        return Geometry("sphere", origin, size=np.array([g.sphere.radius]))
    return None


def read_urdf(path: str | os.PathLike) -> Tree:
    """Parse a URDF into a :class:`Tree`. Raises HandError naming the problem and the fix."""
    path = Path(path)
    if not path.is_file():
        raise HandError(f"URDF {path} does not exist")
    try:
        # yourdfpy silently recovers from malformed XML; a broken file must be an error.
        import xml.etree.ElementTree as ET
        if ET.parse(path).getroot().tag != "robot":
            raise HandError(f"URDF {path} has no <robot> root element")
        urdf = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False,
                                  load_collision_meshes=False)
    except HandError:
        raise
    except Exception as e:  # ElementTree/yourdfpy raise many types
        raise HandError(f"URDF {path} does not parse ({type(e).__name__}: {e}); "
                        "check that it is well-formed XML with <robot>, <link> and <joint>") from e
    robot = urdf.robot
    if not robot.links:
        raise HandError(f"URDF {path} has no links")
    urdf_dir = path.parent
    links = {}
    for l in robot.links:
        vis = tuple(g for g in (_geometry(v, urdf_dir, l.name) for v in l.visuals) if g)
        col = tuple(g for g in (_geometry(c, urdf_dir, l.name) for c in l.collisions) if g)
        mass = com = inertia = None
        if l.inertial is not None and l.inertial.mass is not None:
            o = np.asarray(l.inertial.origin if l.inertial.origin is not None else np.eye(4))
            mass = float(l.inertial.mass)
            com = o[:3, 3].copy()
            inertia = o[:3, :3] @ np.asarray(l.inertial.inertia, float) @ o[:3, :3].T
        links[l.name] = Link(l.name, vis, col, mass, com, inertia)

    by_parent: dict[str, list] = {}
    children = set()
    for j in robot.joints:
        if j.parent not in links or j.child not in links:
            raise HandError(f"joint {j.name!r} in {path} refers to a missing link "
                            f"({j.parent!r} -> {j.child!r})")
        if j.type in ("floating", "planar"):
            raise HandError(f"joint {j.name!r} in {path} is {j.type}; only fixed, revolute, "
                            "continuous and prismatic joints are supported in a hand")
        if j.child in children:
            raise HandError(f"link {j.child!r} in {path} has two parent joints; a URDF is a tree")
        children.add(j.child)
        by_parent.setdefault(j.parent, []).append(j)
    roots = [n for n in links if n not in children]
    if len(roots) != 1:
        raise HandError(f"URDF {path} must have exactly one root link, found {roots}")

    joints: list[Joint] = []

    def visit(link: str):
        for j in by_parent.get(link, []):
            lim = j.limit
            if j.type == "continuous":
                lo, hi = -np.pi, np.pi
            elif j.type in MOVING:
                if lim is None or lim.lower is None or lim.upper is None:
                    raise HandError(f"joint {j.name!r} in {path} has no <limit lower upper>; add one")
                lo, hi = float(lim.lower), float(lim.upper)
                if not lo <= hi:
                    raise HandError(f"joint {j.name!r} in {path} has lower {lo} > upper {hi}")
            else:
                lo = hi = 0.0
            mimic = None
            if j.mimic is not None:
                mimic = (j.mimic.joint, float(j.mimic.multiplier if j.mimic.multiplier is not None
                                              else 1.0),
                         float(j.mimic.offset if j.mimic.offset is not None else 0.0))
            axis = np.asarray(j.axis if j.axis is not None else [1, 0, 0], float)
            if j.type in MOVING and np.linalg.norm(axis) < 1e-9:
                raise HandError(f"joint {j.name!r} in {path} has a zero axis")
            joints.append(Joint(
                j.name, j.type, j.parent, j.child,
                np.asarray(j.origin if j.origin is not None else np.eye(4), float),
                axis / max(np.linalg.norm(axis), 1e-12), lo, hi,
                None if lim is None or lim.effort is None else float(lim.effort), mimic))
            visit(j.child)

    visit(roots[0])
    names = {j.name for j in joints}
    for j in joints:
        if j.mimic and j.mimic[0] not in names:
            raise HandError(f"joint {j.name!r} in {path} mimics unknown joint {j.mimic[0]!r}")
    actuated = tuple(n for n in urdf.actuated_joint_names)
    return Tree(path, robot.name, roots[0], links, tuple(joints), actuated)


def geometry_mesh(g: Geometry) -> trimesh.Trimesh:
    """A geometry element as a triangle mesh in the link frame (metres)."""
    if g.kind == "mesh":
        try:
            m = trimesh.load(str(g.path), force="mesh", process=False)
        except Exception as e:
            raise HandError(f"mesh {g.path} does not load ({e}); replace the file") from e
        if not isinstance(m, trimesh.Trimesh) or len(m.faces) == 0:
            raise HandError(f"mesh {g.path} has no triangles; replace the file")
        if not np.isfinite(np.asarray(m.vertices)).all():
            # caught here: downstream (keypoints' cKDTree, MuJoCo) fails with no file named
            bad = int((~np.isfinite(np.asarray(m.vertices))).any(axis=1).sum())
            raise HandError(f"mesh {g.path} has {bad} NaN/inf vertices; fix or re-export the file")
        m = trimesh.Trimesh(np.asarray(m.vertices) * g.scale, m.faces, process=False)
    elif g.kind == "box":
        m = trimesh.creation.box(extents=g.size)
    elif g.kind == "cylinder":
        m = trimesh.creation.cylinder(radius=g.size[0], height=g.size[1], sections=24)
    else:
        m = trimesh.creation.icosphere(subdivisions=2, radius=g.size[0])
    m.apply_transform(g.origin)
    return m


def link_surface(link: Link) -> trimesh.Trimesh | None:
    """The link's surface (visual meshes, else collision ones) in the link frame, or None."""
    geoms = link.visuals or link.collisions
    if not geoms:
        return None
    mesh = trimesh.util.concatenate([geometry_mesh(g) for g in geoms])
    if mesh.area <= 0:
        raise HandError(f"link {link.name!r} has geometry with no surface area; fix its meshes")
    return mesh
