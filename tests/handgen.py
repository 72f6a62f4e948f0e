"""Hands and objects made by the tests themselves (never shipped, never one of the shared hands).

``three_finger_hand`` writes a parametric three-finger URDF with its meshes in any format trimesh
exports (``.glb`` by default, the format the converter once refused) and, by default, a mimic
coupling whose limits disagree: each distal joint follows its proximal one 1:1, but the distal
limit (1.0 rad) is below the proximal's (1.4 rad), so the feasible set is proximal <= 1.0.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

PALM = (0.09, 0.09, 0.02)          # m, box
PHALANX = (0.011, 0.045)           # m, capsule radius and length
PROXIMAL_LIMIT = (0.0, 1.4)        # rad
DISTAL_LIMIT = (0.0, 1.0)          # rad: a 1:1 mimic of the proximal joint leaves it above 1.0


def _inertial(mass: float, size: float) -> str:
    i = mass * size * size / 6.0
    return (f'<inertial><origin xyz="0 0 0"/><mass value="{mass}"/>'
            f'<inertia ixx="{i:.3e}" iyy="{i:.3e}" izz="{i:.3e}" ixy="0" ixz="0" iyz="0"/></inertial>')


def _link(name: str, mesh: str, origin: str, mass: float, size: float) -> str:
    geom = f'<geometry><mesh filename="meshes/{mesh}"/></geometry>'
    return (f'<link name="{name}">{_inertial(mass, size)}'
            f'<visual><origin xyz="{origin}"/>{geom}</visual>'
            f'<collision><origin xyz="{origin}"/>{geom}</collision></link>')


def three_finger_hand(folder: str | Path, mesh_ext: str = "glb", conflicting_mimic: bool = True,
                      name: str = "testhand") -> Path:
    """Write ``folder/<name>.urdf`` and ``folder/meshes/*.<mesh_ext>``; returns the URDF path.

    The palm's normal is +z; three fingers stand on its top face 120 degrees apart and curl towards
    the palm's axis. Joints: ``f{i}_proximal`` (actuated) and ``f{i}_distal`` (mimic of it).
    """
    folder = Path(folder)
    (folder / "meshes").mkdir(parents=True, exist_ok=True)
    r, length = PHALANX
    trimesh.creation.box(extents=PALM).export(folder / "meshes" / f"palm.{mesh_ext}")
    trimesh.creation.capsule(height=length - 2 * r, radius=r).export(
        folder / "meshes" / f"phalanx.{mesh_ext}")
    links = [_link("palm", f"palm.{mesh_ext}", "0 0 0", 0.3, PALM[0])]
    joints = []
    distal = DISTAL_LIMIT if conflicting_mimic else PROXIMAL_LIMIT
    for i in range(3):
        a = 2 * np.pi * i / 3
        c, s = np.cos(a), np.sin(a)
        x, y = 0.032 * c, 0.032 * s
        # Rotate the finger frame so that +y of the joint axis is tangent and +x points outwards.
        rpy = f"0 0 {a:.6f}"
        for part, parent, xyz, lim, mimic in (
                ("proximal", "palm", f"{x:.6f} {y:.6f} {PALM[2] / 2 + r:.6f}", PROXIMAL_LIMIT, None),
                ("distal", f"f{i}_proximal", f"0 0 {length:.6f}", distal, f"f{i}_proximal")):
            child = f"f{i}_{part}"
            links.append(_link(child, f"phalanx.{mesh_ext}", f"0 0 {length / 2:.6f}", 0.03, length))
            m = f'<mimic joint="{mimic}" multiplier="1.0" offset="0.0"/>' if mimic else ""
            # Negative y: positive angles curl the finger inwards (towards the palm's axis).
            joints.append(
                f'<joint name="{child}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
                f'<origin xyz="{xyz}" rpy="{rpy if part == "proximal" else "0 0 0"}"/><axis xyz="0 -1 0"/>'
                f'<limit lower="{lim[0]}" upper="{lim[1]}" effort="2.0" velocity="3.0"/>{m}</joint>')
    text = f'<?xml version="1.0"?>\n<robot name="{name}">\n' + "\n".join(links + joints) + "\n</robot>\n"
    path = folder / f"{name}.urdf"
    path.write_text(text)
    return path


def box_object(path: str | Path, extents=(0.05, 0.05, 0.08)) -> Path:
    """A trimesh primitive written as a mesh file (format from the suffix)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    trimesh.creation.box(extents=extents).export(path)
    return path
