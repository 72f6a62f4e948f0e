"""Robust success of the committed training grasps: each grasp judged under the nominal test and
every variant of ``sim.ROBUST_VARIANTS`` (MuJoCo C, all cores), per (hand, object) pair, by the
data stage's judge (``mango_jax.dataset.robust``, ``python -m mango_jax data robust-judge``),
with a results record of survivors per variant and their attribution.

    # a fixed subset: the first 20 grasps of every pair (the measured table in results/robust.md)
    python experiments/robust_judge.py --per-pair 20 --record experiments/results/robust_trainset.json
    # every grasp of the set (19,982), resumable
    python experiments/robust_judge.py --all

Per pair one file ``<out-dir>/<hand>/<object>.npz`` (written atomically; a pair whose file exists
with the same setting and grasps is skipped, so a killed run resumes where it stopped): the grasp
indices into the pair's file, the nominal and per-variant success / displacement / diverged
arrays, robust [n], and the wall seconds of the nominal test and of each variant (scene build +
rollout; closing directions once, counted in the nominal's). ``--record`` aggregates every
pair file present into a results record (eval.records format): per hand and variant the
survivors, the robust rate and grasps/s. ``--report`` only aggregates.
"""
from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
from pathlib import Path

from mango_jax import dataset, sim
from mango_jax.dataset import robust
from mango_jax.eval import records
from mango_jax.sim import variants as variants_lib

ROOT = Path(__file__).resolve().parent.parent
GRASPS = dataset.GRASPS_DIR
RESULTS = ROOT / "experiments" / "results"


def write_record(path: Path, per_hand: dict, variants, command: str, n_per_pair: int,
                 report_only: bool = False) -> None:
    names = [v.name for v in variants]
    if any(a["pairs_full"] < a["pairs"] for a in per_hand.values() if a["n"]):
        columns = ["hand", "pairs", "grasps", "nominal reproduced", "robust", "robust %",
                   "robust, starting <= 10 mm deep", "mean start depth robust / other (mm)"]
        rows = _cascade_rows(per_hand)
    else:
        columns = ["hand", "pairs", "n", "nominal"] + names + ["robust", "robust %"]
        rows = _full_rows(per_hand, names)
    _write(path, per_hand, variants, command, n_per_pair, report_only, columns, rows)


def _cascade_rows(per_hand: dict) -> list[list]:
    """Per hand (and all): counts and robust rates; the variants' survivors are not comparable
    across cascade files (each ran only the grasps the earlier ones passed)."""
    rows, tot = [], dict(pairs=0, n=0, nominal=0, robust=0, shallow=0)
    for h, a in per_hand.items():
        if not a["n"]:
            continue
        shallow = sum(b["robust"] for k, b in a["robust_by_penetration_mm"].items()
                      if float(k.split("-")[1]) <= 10)
        m = a["mean_penetration_mm"]
        rows.append([h, a["pairs"], a["n"], a["nominal"], a["robust"], round(100 * a["robust_rate"], 1),
                     shallow, f"{m['robust']:.1f} / {m['not_robust']:.1f}"])
        for k in ("pairs", "n", "nominal", "robust"):
            tot[k] += a[k]
        tot["shallow"] += shallow
    if len(rows) > 1:
        rows.append(["all", tot["pairs"], tot["n"], tot["nominal"], tot["robust"],
                     round(100 * tot["robust"] / tot["n"], 1), tot["shallow"], ""])
    return rows


def _full_rows(per_hand: dict, names: list[str]) -> list[list]:
    rows = []
    tot = dict(pairs=0, n=0, nominal=0, robust=0, **{v: 0 for v in names})
    for h, a in per_hand.items():
        if not a["n"]:
            continue
        rows.append([h, a["pairs"], a["n"], a["nominal"]] + [a["survive"][v] for v in names]
                    + [a["robust"], round(100 * a["robust_rate"], 1)])
        for k in ("pairs", "n", "nominal", "robust"):
            tot[k] += a[k]
        for v in names:
            tot[v] += a["survive"][v]
    if tot["n"]:
        rows.append(["all", tot["pairs"], tot["n"], tot["nominal"]] + [tot[v] for v in names]
                    + [tot["robust"], round(100 * tot["robust"] / tot["n"], 1)])
    return rows


def _write(path, per_hand, variants, command, n_per_pair, report_only, columns, rows) -> None:
    numbers = dict(per_hand=per_hand, per_pair=n_per_pair,
                   variants=[dict(name=v.name, kind=v.kind, description=v.description,
                                  set=list(v.set), scale=list(v.scale), hand_collision=v.hand_collision,
                                  decomposition=(None if v.decomposition is None else
                                                 dict(max_hulls=v.decomposition.max_hulls,
                                                      threshold=v.decomposition.threshold,
                                                      max_vertices_per_hull=v.decomposition.max_vertices_per_hull)))
                             for v in variants],
                   nominal=json.loads(dataset.sim_signature()))
    records.write_record(path, command=command, device="2-core CPU (MuJoCo C, 2 threads)",
                         columns=columns, rows=rows, numbers=numbers,
                         note=("survivors per variant among grasps that are nominal successes; "
                               if "robust %" == columns[-1] else "") + "robust = nominal and every variant"
                              + ("; aggregated from pair files judged by the same command without "
                                 "--report" if report_only else ""))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--all", action="store_true", help="every grasp of every pair")
    g.add_argument("--per-pair", type=int, default=20, help="the first N grasps of each pair")
    p.add_argument("--hands", default="shadowhand,allegro,barrett")
    p.add_argument("--objects", default="", help="comma-separated subset of objects (default: all)")
    p.add_argument("--variants", default=",".join(v.name for v in sim.ROBUST_VARIANTS))
    p.add_argument("--cascade", action="store_true",
                   help="drop a grasp once a variant fails it (same robust labels, fewer rollouts; "
                        "per-variant survivors then count only the grasps each variant ran)")
    p.add_argument("--nthread", type=int, default=os.cpu_count())
    p.add_argument("--out-dir", type=Path, default=None,
                   help="pair files (default results/robust_trainset_n<N>, or _all)")
    p.add_argument("--record", type=Path, default=None, help="write the aggregate record here")
    p.add_argument("--report", action="store_true", help="only aggregate the pair files present")
    a = p.parse_args(argv)
    n_per_pair = 0 if a.all else a.per_pair
    variants = variants_lib.by_name(a.variants)
    hands = [h for h in a.hands.split(",") if h]
    objects = [o for o in a.objects.split(",") if o]
    out_dir = a.out_dir or RESULTS / ("robust_trainset_all" if a.all else f"robust_trainset_n{n_per_pair}")
    sig = robust.judge_setting(variants, n_per_pair, a.cascade)
    if not a.report:
        robust.judge_robust(GRASPS, out_dir, hands, objects, variants, n_per_pair, a.cascade, a.nthread)
    per_hand = robust.aggregate_robust(out_dir, hands, variants, sig)
    for h, acc in per_hand.items():
        # per-variant survivors only from files judged in full (a cascade file ran each variant
        # only on what the earlier ones passed)
        keys = ("pairs", "n", "nominal", "robust") + (("survive",) if acc["pairs_full"] else ())
        print(h, json.dumps({k: acc[k] for k in keys}),
              "grasps/s", json.dumps(acc.get("grasps_per_s", {})), flush=True)
    if a.record:
        cmd = "python experiments/robust_judge.py " + " ".join(shlex.quote(x) for x in (argv or sys.argv[1:]))
        write_record(a.record, per_hand, variants, cmd, n_per_pair, report_only=a.report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
