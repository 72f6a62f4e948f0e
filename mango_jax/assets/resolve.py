"""Asset resolution (host side): where hand URDFs, object meshes and the benchmark splits live.

The asset root is, in order: ``$MANGO_ASSETS``, ``./assets`` (what ``make assets`` writes),
``../shared/assets`` (both relative to the working directory). Layout under the root::

    hands/<hand>/<hand>.urdf (+ meshes)
    objects/<dataset>/<name>/<name>.ply
    splits/benchmark.json

The project carries its own copies of ``manifest.json`` and ``splits/benchmark.json``
(``mango_jax/data``), so splits resolve even before any mesh is downloaded.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

from mango_jax.assets.paths import SPLITS_PATH

_FIX = "run `make assets` (downloads and converts them into ./assets) or set $MANGO_ASSETS"


class AssetError(FileNotFoundError):
    """A required asset is missing or corrupt; the message names the file and the fix."""


def candidate_roots() -> list[Path]:
    """Asset roots in resolution order (existing or not)."""
    roots = []
    if os.environ.get("MANGO_ASSETS"):
        roots.append(Path(os.environ["MANGO_ASSETS"]).expanduser())
    roots.append(Path.cwd() / "assets")
    roots.append(Path.cwd().parent / "shared" / "assets")
    return roots


def asset_root() -> Path:
    """First existing asset root. Raises AssetError listing the places searched."""
    env = os.environ.get("MANGO_ASSETS")
    if env and not Path(env).expanduser().is_dir():
        raise AssetError(f"$MANGO_ASSETS={env!r} is not a directory; fix the path or unset it")
    for root in candidate_roots():
        if (root / "hands").is_dir() or (root / "objects").is_dir():
            return root
    raise AssetError(
        "no asset root found (searched: " + ", ".join(str(r) for r in candidate_roots()) + "); " + _FIX)


def list_hands(root: Path | None = None) -> list[str]:
    """Names of hands with a URDF under ``<root>/hands/<name>/<name>.urdf``, sorted."""
    root = root or asset_root()
    return sorted(p.name for p in (root / "hands").iterdir() if (p / f"{p.name}.urdf").is_file())


def hand_urdf(name: str, root: Path | None = None) -> Path:
    """Path of a hand's URDF. Raises AssetError (listing known hands) for an unknown name."""
    root = root or asset_root()
    path = root / "hands" / name / f"{name}.urdf"
    if not path.is_file():
        known = list_hands(root) if (root / "hands").is_dir() else []
        raise AssetError(f"unknown hand {name!r}: {path} does not exist; known hands: {known}")
    return path


def load_splits() -> dict:
    """The benchmark splits (``cmap.train``, ``cmap.test``, ``ycb_novel.test``, hand roles)."""
    return json.loads(SPLITS_PATH.read_text())


def split_objects(split: str) -> list[str]:
    """Object names (``dataset+name``) of a split such as ``'cmap.train'``."""
    splits = load_splits()
    group, _, part = split.partition(".")
    if group not in splits or not isinstance(splits[group], dict) or part not in splits[group]:
        valid = [f"{g}.{p}" for g, v in splits.items() if isinstance(v, dict)
                 for p, lst in v.items() if isinstance(lst, list)]
        raise KeyError(f"unknown split {split!r}; valid splits: {valid}")
    return list(splits[group][part])


def all_objects() -> list[str]:
    """Every object named by the benchmark splits, deduplicated, in split order."""
    seen: dict[str, None] = {}
    for split in ("cmap.train", "cmap.test", "ycb_novel.test"):
        for name in split_objects(split):
            seen.setdefault(name, None)
    return list(seen)


class UnknownObjectError(KeyError):
    """An object name no split holds. A KeyError (callers catch it as one) whose str() is its
    message, not the quoted repr KeyError gives."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


LIST_OBJECTS = "python -c \"import mango_jax.assets as a; print(*a.all_objects(), sep=chr(10))\""


def object_path(name: str, root: Path | None = None) -> Path:
    """Mesh path of a benchmark object ``dataset+name``. Raises AssetError naming the fix."""
    dataset, sep, obj = name.partition("+")
    if not sep or not dataset or not obj:
        raise UnknownObjectError(f"object name {name!r} is not of the form 'dataset+name' "
                                 f"(e.g. 'ycb+banana'); list them with `{LIST_OBJECTS}`")
    root = root or asset_root()
    path = root / "objects" / dataset / obj / f"{obj}.ply"
    if not path.is_file():
        if name not in all_objects():
            raise UnknownObjectError(f"unknown object {name!r}; benchmark objects are listed in "
                                     f"{SPLITS_PATH}; list them with `{LIST_OBJECTS}`")
        raise AssetError(f"object mesh {path} is missing; {_FIX}")
    return path


def check_split_hands(names, split: str, use: str) -> list[str]:
    """``names`` checked against the benchmark's hands: a name no split holds is an unknown hand
    (a typo, listed with the known ones), one outside ``split`` is refused with ``use`` (why)."""
    table = load_splits().get("hands", {})
    known = sorted({h for v in table.values() if isinstance(v, list) for h in v})
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ValueError(f"unknown hand(s) {unknown}; known: {', '.join(known)}")
    allowed = split_hands(split)
    bad = [n for n in names if n not in allowed]
    if bad:
        raise ValueError(f"hands {bad} are not in the benchmark split hands.{split} ({allowed}); {use}")
    return list(names)


def check_object_names(names) -> list[str]:
    """Raise ValueError naming any object that no benchmark split holds, and how to list them."""
    known = set(all_objects())
    bad = [n for n in names if n not in known]
    if bad:
        raise ValueError(f"unknown object(s) {bad}; objects are named dataset+name, e.g. "
                         f"{sorted(known)[0]!r}; list them with `{LIST_OBJECTS}`")
    return list(names)


def split_hands(split: str) -> list[str]:
    """Hand names of a ``hands`` entry of the benchmark split file (``seen``, ``unseen``)."""
    table = load_splits().get("hands", {})
    if split not in table or not isinstance(table[split], list):
        valid = [k for k, v in table.items() if isinstance(v, list)]
        raise ValueError(f"unknown hands split {split!r} in {SPLITS_PATH}; valid: {valid}")
    return list(table[split])
