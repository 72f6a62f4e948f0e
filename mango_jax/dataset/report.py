"""The graspdata report (host side): the training set's and the baseline's numbers as markdown,
from the stored files; hand-written notes below the marker survive regeneration."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mango_jax import assets
from mango_jax.assets.fileio import atomic_write
from mango_jax.dataset.baseline import baseline_table
from mango_jax.dataset.grasps import (DEFAULT_ROOT, GRASPS_DIR, TEST_SPLITS, TRAIN_SPLIT,
                                      joint_diversity, load_grasps, seen_hands)


def write_report(path: Path = DEFAULT_ROOT / "graspdata.md", grasps_dir: Path = GRASPS_DIR,
                 cache: Path = DEFAULT_ROOT / "baseline", notes: str = "") -> str:
    """Write the report to ``path`` from the grasp set in ``grasps_dir`` and the baseline cache
    ``cache``; returns its text."""
    hands_ = seen_hands()
    lines = ["# graspdata: training grasps, contact priors, optimisation baseline", "",
             "Written by `python -m mango_jax data report` from the stored files.", ""]
    lines += ["## Training grasp set (cmap.train, seen hands)", "",
              "| hand | pairs | candidates | sim success before filtering | near-duplicates dropped "
              "| kept | min kept per pair | pairs with >= 80 kept | diversity (rad) "
              "| sim penetration at q, mean / p95 (mm) | synth s | sim s |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    total = 0
    for hn in hands_:
        try:
            g = load_grasps(hn, grasps_dir)
        except FileNotFoundError:
            lines.append(f"| {hn} | 0 | - | - | - | - | - | - | - | - | - | - |")
            continue
        st = g["stats"]
        nc = sum(s["n_candidates"] for s in st)
        ns = sum(s["n_success"] for s in st)
        total += len(g["q"])
        lines.append(f"| {hn} | {len(st)} | {nc} | {100 * ns / max(nc, 1):.1f}% | "
                     f"{sum(s['n_duplicates'] for s in st)} | {len(g['q'])} | "
                     f"{min(s['n_kept'] for s in st)} | {sum(s['n_kept'] >= 80 for s in st)} | "
                     f"{joint_diversity(g['q']):.3f} | {1e3 * np.nanmean(g['penetration']):.2f} / "
                     f"{1e3 * np.nanpercentile(g['penetration'], 95):.1f} | "
                     f"{sum(s['synth_seconds'] for s in st):.0f} | {sum(s['sim_seconds'] for s in st):.0f} |")
    n_train = len(assets.split_objects(TRAIN_SPLIT))
    lines += ["", f"Total grasps kept: {total} (target >= 14,000, >= 80 per pair; {len(hands_)} hands x "
              f"{n_train} objects = {len(hands_) * n_train} pairs).", "",
              "Per pair (kept / candidates):", ""]
    for hn in hands_:
        try:
            st = load_grasps(hn, grasps_dir)["stats"]
        except FileNotFoundError:
            continue
        lines.append(f"- {hn}: " + ", ".join(f"{s['object']} {s['n_kept']}/{s['n_candidates']}"
                                            for s in sorted(st, key=lambda s: s["n_kept"])))
    lines.append("")
    tab = baseline_table(cache)
    if tab:
        unseen = assets.split_hands("unseen")
        cols = [f"{label} {h}" for label in ("CMAP", "MGG") for h in [*hands_, "Avg.", *unseen]]
        lines += ["## Optimisation baseline (Table I layout): simulation success (%), mean +- std over "
                  "3 seeds, 100 grasps per object", "",
                  "| Method | " + " | ".join(cols) + " |", "|" + " --- |" * (len(cols) + 1)]
        cells = []
        for split in TEST_SPLITS:
            seeds = []
            for hn in hands_:
                t = tab.get((hn, split))
                cells.append(f"{t['mean']:.2f} +- {t['std']:.2f}" if t else "-")
                if t:
                    seeds.append(t["per_seed"])
            if len(seeds) == len(hands_):
                avg = np.mean(np.asarray(seeds), 0)
                cells.append(f"{avg.mean():.2f} +- {avg.std():.2f}")
            else:
                cells.append("-")
            cells += ["-*"] * len(unseen)
        lines.append("| synth (DexGraspNet-style) | " + " | ".join(cells) + " |")
        lines += ["", "*optimisation-based: no unseen-hand transfer (as in the paper).", "",
                  "| hand | split | objects | diversity (rad) | penetration (mm, mean of per-grasp max) "
                  "| synth s |", "| --- | --- | --- | --- | --- | --- |"]
        for (hn, split), t in tab.items():
            lines.append(f"| {hn} | {split} | {t['n_objects']}/{t['n_expected']} | {t['diversity']:.3f} "
                         f"| {t['penetration_mm']:.2f} | {t['synth_seconds']:.0f} |")
    # Hand-written measurements below the marker survive regeneration.
    marker = "<!-- notes: kept by `graspdata report` -->"
    old = path.read_text() if path.is_file() else ""
    kept = old[old.index(marker):] if marker in old else marker + "\n"
    if notes:
        kept += "\n" + notes + "\n"
    text = "\n".join(lines) + "\n" + kept
    atomic_write(path, text.encode())
    return text
