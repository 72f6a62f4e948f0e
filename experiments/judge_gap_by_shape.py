"""Where MJX and MuJoCo C disagree on Table I's grasps, by object shape: per object the MJX - C
success gap (points, on the same grasps), its correlation with the sphericity of the mesh's
convex hull (pi^(1/3) (6V)^(2/3) / A: 1 for a sphere; the hull, because several benchmark meshes
are open and their own volume is meaningless), and the mean gap on near-spherical objects
(sphericity > --round) against the rest, per hand. Reads the files both judges labelled.

    python -m experiments.judge_gap_by_shape --results experiments/results/table1_v3r4 --seed 0
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from mango_jax import assets, objects
from mango_jax.eval import table1


def sphericity(mesh) -> float:
    """Of the convex hull (closed for any input mesh): 1 for a sphere, less for anything else."""
    h = mesh.convex_hull
    return float(np.pi ** (1 / 3) * (6 * abs(h.volume)) ** (2 / 3) / h.area)


def study_args(ap: argparse.ArgumentParser) -> None:
    """The arguments the per-grasp gap studies (``judge_gap_contacts``, ``judge_gap_phases``) share."""
    ap.add_argument("--results", type=Path, required=True, help="a Table I folder (eval run --out)")
    ap.add_argument("--splits", default="cmap.test,ycb_novel.test")
    ap.add_argument("--hands", default=None, help="comma-separated (default: the split file's seen and unseen hands)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--round", type=float, default=0.9, help="sphericity above which an object counts as round")


def study_objects(a: argparse.Namespace) -> tuple[list[str], list[str], list[tuple[str, bool]], list[str]]:
    """The studies' objects: the round ones of the splits, as many others (in split order), both as
    (name, is_round) pairs, and the hands -> (round, other, pairs, hands)."""
    names = [o for s in a.splits.split(",") for o in assets.split_objects(s)]
    sph = {o: sphericity(objects.load_object(o).mesh) for o in names}
    rnd = [o for o in names if sph[o] > a.round]
    other = [o for o in names if sph[o] <= a.round][:len(rnd)]
    hands = a.hands.split(",") if a.hands else list(assets.split_hands("seen")) + list(assets.split_hands("unseen"))
    return rnd, other, [(o, True) for o in rnd] + [(o, False) for o in other], hands


def judged_files(results: Path, hand: str, objs: list[tuple[str, bool]], seed: int):
    """(object, is_round, its result file's arrays) for each of objs whose file of this seed both
    judges labelled."""
    for obj, is_round in objs:
        f = next(iter(Path(results).glob(f"{hand}/*/{obj}_s{seed}.npz")), None)
        if f is not None:
            z = np.load(f)
            if "success_mjx" in z.files:
                yield obj, is_round, z


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", required=True, help="a Table I folder (eval run --out)")
    ap.add_argument("--splits", default="cmap.test,ycb_novel.test")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--round", type=float, default=0.9, help="sphericity above which an object counts as round")
    a = ap.parse_args(argv)
    shape = {}
    per_hand: dict = {}
    for split in a.splits.split(","):
        for obj in assets.split_objects(split):
            for hand in assets.split_hands("seen") + assets.split_hands("unseen"):
                p = table1.result_path(Path(a.results), hand, split, obj, a.seed)
                if not p.is_file():
                    continue
                z = np.load(p)
                if "success_mjx" not in z or "success_c" not in z:
                    continue
                if obj not in shape:
                    shape[obj] = sphericity(objects.load_object(obj).mesh)
                gap = 100 * (z["success_mjx"].astype(bool).mean() - z["success_c"].astype(bool).mean())
                per_hand.setdefault(hand, []).append((shape[obj], float(gap)))
    if not per_hand:
        raise SystemExit(f"{a.results}: no file of seed {a.seed} has both judges' labels")
    print(json.dumps({"round_objects": sorted(o for o, v in shape.items() if v > a.round)}))
    for hand, rows in per_hand.items():
        s, g = np.asarray(rows).T
        hi = s > a.round
        print(json.dumps({"hand": hand, "objects": len(s), "corr_sphericity_gap": round(float(np.corrcoef(s, g)[0, 1]), 2),
                          "round_objects": int(hi.sum()), "gap_round": round(float(g[hi].mean()), 1) if hi.any() else None,
                          "gap_other": round(float(g[~hi].mean()), 1) if (~hi).any() else None}))


if __name__ == "__main__":
    main()
