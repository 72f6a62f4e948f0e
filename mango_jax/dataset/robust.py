"""Robust labels in the grasp set (training set v2, issue 18): every stored grasp judged under the
nominal simulation test and each variant of ``sim.ROBUST_VARIANTS`` (``experiments/robust_judge.py
--all`` writes one file per pair), merged into the grasp set's pair files as ``robust`` [n] bool
and ``robust_setting`` (what they were judged under). The field model's data then keeps the robust
grasps (``FieldDataConfig.grasps = "robust"``).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from mango_jax.assets.fileio import BadFileError, atomic_path, load_npz
from mango_jax.dataset.candidates import sim_signature


def judged_labels(judged: Path, hand: str, obj: str, n: int) -> tuple[np.ndarray, str]:
    """(robust [n] bool, setting) of one pair from the judge's file; raises when the pair was not
    judged over all n grasps with the current nominal test."""
    path = Path(judged) / hand / f"{obj}.npz"
    fix = f"judge it: python experiments/robust_judge.py --all --hands {hand} --objects {obj}"
    if not path.is_file():
        raise FileNotFoundError(f"pair {hand}/{obj} has no robust labels ({path} is missing); {fix}")
    z = load_npz(path, ("setting", "index", "robust"), what="robust-judge file")
    setting = str(z["setting"])
    if json.loads(setting).get("nominal") != sim_signature():
        raise BadFileError(f"{path} was judged with another nominal simulation test; {fix}")
    if len(z["index"]) != n or not np.array_equal(z["index"], np.arange(n)):
        raise BadFileError(f"{path} covers {len(z['index'])} of the pair's {n} grasps; {fix}")
    return z["robust"].astype(bool), setting


def merge_robust(judged: Path, grasps_dir: Path, hands: list[str]) -> dict:
    """Write ``robust`` / ``robust_setting`` into every pair file of ``hands`` under ``grasps_dir``
    (atomically, other arrays unchanged). Every pair is checked before the first write.
    Returns {hand: {pairs, n, robust, pairs_below: {object: robust}}} (below 80 robust)."""
    todo, summary = [], {}
    for h in hands:
        files = sorted(f for f in (Path(grasps_dir) / h).glob("*.npz") if not f.name.startswith("."))
        if not files:
            raise FileNotFoundError(f"no grasps of hand {h!r} under {grasps_dir}")
        s = summary.setdefault(h, dict(pairs=0, n=0, robust=0, pairs_below={}))
        for f in files:
            z = load_npz(f, ("q",), what="grasp file")
            rob, setting = judged_labels(judged, h, f.stem, len(z["q"]))
            todo.append((f, z, rob, setting))
            s["pairs"] += 1
            s["n"] += len(rob)
            s["robust"] += int(rob.sum())
            if rob.sum() < 80:
                s["pairs_below"][f.stem] = int(rob.sum())
    for f, z, rob, setting in todo:
        arrays = {k: z[k] for k in z if k not in ("robust", "robust_setting")}
        with atomic_path(f) as tmp:
            np.savez_compressed(tmp, **arrays, robust=rob, robust_setting=np.asarray(setting))
    return summary
