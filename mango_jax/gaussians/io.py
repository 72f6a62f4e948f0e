"""Save/load primitives: the project's npz format and the standard 3DGS binary .ply.

npz keys: means [G, 3], quats [G, 4] wxyz, scales [G, 3] (std devs, sorted ascending), normals [G, 3],
opacity [G] (all float32, metres), plus ``kind`` (method), ``name`` (object) and ``meta`` (JSON string:
config, timings). ``has_covariance`` is False for the point-cloud variant (its scales are a nominal
isotropic spacing, not a fitted covariance).

.ply: binary little-endian vertex elements with float properties
x y z nx ny nz f_dc_0 f_dc_1 f_dc_2 opacity scale_0 scale_1 scale_2 rot_0 rot_1 rot_2 rot_3,
the layout of INRIA 3DGS (opacity as a logit, scales as logs, rot wxyz). f_dc encodes the outward
normal as colour, (n + 1) / 2 = 0.5 + C0 * f_dc, so viewers show normal-coloured plates.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from mango_jax.assets import package_data
from mango_jax.assets.fileio import atomic_path
from mango_jax.assets.fileio import load_npz as _load_npz_checked
from mango_jax.gaussians.fit import Primitives

COMMITTED = package_data("gaussians")    # the committed fits of the benchmark objects (read only)
SH_C0 = 0.28209479177387814
PLY_FIELDS = ("x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2", "opacity",
              "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3")


def mesh_source(target: str | os.PathLike) -> str:
    """What a fit records (``meta["mesh_source"]``) to find its mesh again: a benchmark name as
    given, a mesh path made absolute (``gaussians quality`` reloads it from any working directory)."""
    return str(Path(target).expanduser().resolve()) if Path(target).suffix else str(target)


def _atomic_write(path: Path, write) -> None:
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        write(f)


def check_primitives(p: Primitives, label: str = "primitives") -> Primitives:
    """Raise ValueError on wrong shapes or non-finite values (names the field and its shape)."""
    g = np.asarray(p.means).shape[0]
    want = {"means": (g, 3), "quats": (g, 4), "scales": (g, 3), "normals": (g, 3), "opacity": (g,)}
    for field, shape in want.items():
        a = np.asarray(getattr(p, field))
        if a.shape != shape:
            raise ValueError(f"{label}.{field}: expected shape {shape} (G={g}), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{label}.{field}: contains NaN/inf; refit the object")
    return p


def save_npz(path: str | Path, p: Primitives, *, name: str, kind: str = "gaussians",
             has_covariance: bool = True, meta: dict | None = None) -> None:
    """Write primitives atomically to ``path`` (.npz)."""
    check_primitives(p, str(path))
    arrays = {k: np.asarray(v, np.float32) for k, v in p._asdict().items()}

    def write(f):
        np.savez_compressed(f, **arrays, name=np.array(name), kind=np.array(kind),
                            has_covariance=np.array(has_covariance),
                            meta=np.array(json.dumps(meta or {}, sort_keys=True)))
    _atomic_write(Path(path), write)


def load_npz(path: str | Path) -> tuple[Primitives, dict]:
    """Read a primitives npz -> (Primitives, info dict with name, kind, has_covariance, meta)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist; fit it with `python -m mango_jax gaussians fit`")
    z = _load_npz_checked(path, (*Primitives._fields, "name", "kind", "has_covariance", "meta"),
                          "Gaussians file")
    p = Primitives(*(z[k].astype(np.float32) for k in Primitives._fields))
    info = {"name": str(z["name"]), "kind": str(z["kind"]), "has_covariance": bool(z["has_covariance"]),
            "meta": json.loads(str(z["meta"]))}
    return check_primitives(p, str(path)), info


def to_ply_array(p: Primitives) -> np.ndarray:
    """Primitives -> structured array [G] with the 3DGS .ply fields (see module docstring)."""
    check_primitives(p)
    g = p.means.shape[0]
    arr = np.zeros(g, dtype=[(f, "<f4") for f in PLY_FIELDS])
    for i, a in enumerate("xyz"):
        arr[a] = p.means[:, i]
        arr["n" + a] = p.normals[:, i]
        arr[f"scale_{i}"] = np.log(np.maximum(p.scales[:, i], 1e-12))
    rgb = 0.5 * (p.normals + 1.0)
    for i in range(3):
        arr[f"f_dc_{i}"] = (rgb[:, i] - 0.5) / SH_C0
    o = np.clip(p.opacity, 1e-6, 1 - 1e-6)
    arr["opacity"] = np.log(o) - np.log1p(-o)
    for i in range(4):
        arr[f"rot_{i}"] = p.quats[:, i]
    return arr


def save_ply(path: str | Path, p: Primitives) -> None:
    """Write a standard 3DGS binary .ply atomically."""
    arr = to_ply_array(p)
    header = ["ply", "format binary_little_endian 1.0", f"element vertex {len(arr)}"]
    header += [f"property float {f}" for f in PLY_FIELDS] + ["end_header"]

    def write(f):
        f.write(("\n".join(header) + "\n").encode("ascii"))
        f.write(arr.tobytes())
    _atomic_write(Path(path), write)


def read_ply(path: str | Path) -> np.ndarray:
    """Read a binary little-endian float-property .ply vertex element -> structured array."""
    data = Path(path).read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    lines = data[:end].decode("ascii").splitlines()
    if lines[0] != "ply" or "binary_little_endian" not in lines[1]:
        raise ValueError(f"{path}: not a binary little-endian .ply")
    n = next(int(x.split()[2]) for x in lines if x.startswith("element vertex"))
    names = [x.split()[2] for x in lines if x.startswith("property float")]
    return np.frombuffer(data[end:], dtype=[(f, "<f4") for f in names], count=n)


def from_ply_array(arr: np.ndarray) -> Primitives:
    """Inverse of ``to_ply_array`` (activations undone: exp scales, sigmoid opacity)."""
    means = np.stack([arr[a] for a in "xyz"], -1)
    normals = np.stack([arr["n" + a] for a in "xyz"], -1)
    scales = np.exp(np.stack([arr[f"scale_{i}"] for i in range(3)], -1))
    quats = np.stack([arr[f"rot_{i}"] for i in range(4)], -1)
    opacity = 1.0 / (1.0 + np.exp(-arr["opacity"]))
    return Primitives(*(np.asarray(x, np.float32) for x in (means, quats, scales, normals, opacity)))
