"""Robust success of the committed training grasps: each grasp judged under the nominal test and
every variant of ``sim.ROBUST_VARIANTS`` (MuJoCo C, all cores), per (hand, object) pair.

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
import time
from pathlib import Path

import numpy as np

from mango_jax import dataset, sim
from mango_jax.assets.fileio import atomic_path
from mango_jax.eval import records
from mango_jax.sim import variants as variants_lib

ROOT = Path(__file__).resolve().parent.parent
GRASPS = dataset.GRASPS_DIR
RESULTS = ROOT / "experiments" / "results"


def setting(variants, n_per_pair, cascade: bool = False) -> str:
    """What a pair file was judged under: the nominal signature, the variants, the subset (and
    the cascade, where a grasp leaves once a variant fails it)."""
    d = dict(nominal=dataset.sim_signature(), variants=[repr(v) for v in variants], per_pair=n_per_pair)
    if cascade:
        d["cascade"] = True
    return json.dumps(d, sort_keys=True)


def pairs(hands, objects):
    """(hand, object, grasp file) per pair: every object of the hand, or ``objects`` in their order."""
    for h in hands:
        files = {f.stem: f for f in sorted((GRASPS / h).glob("*.npz"))}
        for o in (objects or list(files)):
            if o in files:
                yield h, o, files[o]


def same_labels(a: str, b: str) -> bool:
    """Two settings give the same robust labels: same nominal test, subset and set of variants
    (their order and the cascade change only which rollouts run)."""
    da, db = json.loads(a), json.loads(b)
    return all(da.get(k) == db.get(k) for k in ("nominal", "per_pair")) and \
        sorted(da.get("variants", [])) == sorted(db.get("variants", []))


def judge_pair(hand, obj, path, out, variants, n_per_pair, nthread, sig, cascade=False) -> dict | None:
    """Judge one pair (skipped when its file is current). Returns the pair's summary."""
    if out.is_file():
        with np.load(out) as z:
            if same_labels(str(z["setting"]), sig):
                return None
    with np.load(path) as z:
        q = z["q"].astype(np.float32)
        stored = z["success"].astype(bool) if "success" in z.files else np.ones(len(q), bool)
    idx = np.arange(len(q)) if n_per_pair <= 0 else np.arange(min(n_per_pair, len(q)))
    r = sim.evaluate_robust(hand, obj, q[idx], backend="c", variants=variants, nthread=nthread,
                            prune="cascade" if cascade else False)
    with atomic_path(out) as tmp:
        np.savez_compressed(
            tmp, setting=np.array(sig), hand=np.array(hand), object=np.array(obj), index=idx,
            stored_success=stored[idx], variants=np.array(r.variants),
            nominal_success=r.nominal.success, nominal_displacement=r.nominal.displacement,
            nominal_diverged=r.nominal.diverged, penetration=r.nominal.penetration,
            success=r.success, displacement=np.stack([x.displacement for x in r.results]),
            diverged=np.stack([x.diverged for x in r.results]), robust=r.robust, evaluated=r.evaluated,
            seconds=np.array(r.seconds))
    return dict(hand=hand, object=obj, **r.summary(),
                seconds=[round(s, 1) for s in r.seconds])


PEN_BINS_MM = (0, 2, 4, 6, 10, 1000)


def _attribution(files, names, sig) -> dict:
    """Which variant costs what: robust over the other variants (leave one out), grasps lost to
    this variant alone, how many variants each grasp fails, failures' displacement (marginal
    20-40 mm or lost >= 0.1 m), and the robust rate per band of initial penetration."""
    S, N, P, D = [], [], [], []
    for f in files:
        with np.load(f) as z:
            if str(z["setting"]) != sig:
                continue
            S.append(z["success"]), N.append(z["nominal_success"]), P.append(z["penetration"])
            D.append(z["displacement"])
    S, N, P, D = np.concatenate(S, 1), np.concatenate(N), np.concatenate(P), np.concatenate(D, 1)
    rob = N & S.all(0)
    out = dict(robust_without={}, lost_only_to={}, failures_marginal={}, failures_lost={})
    for k, v in enumerate(names):
        others = N & np.delete(S, k, 0).all(0)
        d = D[k][~S[k]]
        out["robust_without"][v] = int(others.sum())
        out["lost_only_to"][v] = int((others & ~S[k]).sum())
        out["failures_marginal"][v] = int(((d >= 0.02) & (d < 0.04)).sum())
        out["failures_lost"][v] = int((d >= 0.1).sum())
    out["variants_failed_histogram"] = np.bincount((~S).sum(0), minlength=len(names) + 1).tolist()
    b = np.digitize(1e3 * P, PEN_BINS_MM) - 1
    out["robust_by_penetration_mm"] = {
        f"{PEN_BINS_MM[i]}-{PEN_BINS_MM[i + 1]}": dict(n=int((b == i).sum()),
                                                       robust=int(rob[b == i].sum()))
        for i in range(len(PEN_BINS_MM) - 1)}
    out["mean_penetration_mm"] = dict(robust=float(1e3 * P[rob].mean()) if rob.any() else None,
                                      not_robust=float(1e3 * P[~rob].mean()) if (~rob).any() else None)
    return out


def aggregate(out_dir: Path, hands, variants, sig) -> dict:
    """Per hand: n, nominal reproduced, robust (every pair file with the same labels as ``sig``);
    survivors, seconds and attribution per variant from the files judged in full (no cascade,
    ``variants`` in this order), ``pairs_full`` of them."""
    names = [v.name for v in variants]
    full_sig = setting(variants, json.loads(sig)["per_pair"], cascade=False)
    per_hand = {}
    for h in hands:
        files = sorted((out_dir / h).glob("*.npz"))
        acc = dict(pairs=0, n=0, stored=0, nominal=0, robust=0, survive={v: 0 for v in names},
                   seconds={v: 0.0 for v in ["nominal"] + names}, diverged={v: 0 for v in ["nominal"] + names},
                   pairs_below_half=[], pairs_full=0)
        for f in files:
            with np.load(f) as z:
                if not same_labels(str(z["setting"]), sig):
                    continue
                acc["pairs"] += 1
                if z["robust"].mean() < 0.5:
                    acc["pairs_below_half"].append(f"{f.stem} {int(z['robust'].sum())}/{len(z['index'])}")
                acc["n"] += len(z["index"])
                acc["stored"] += int(z["stored_success"].sum())
                acc["nominal"] += int(z["nominal_success"].sum())
                acc["robust"] += int(z["robust"].sum())
                if str(z["setting"]) != full_sig:
                    continue
                acc["pairs_full"] += 1
                acc["diverged"]["nominal"] += int(z["nominal_diverged"].sum())
                for k, v in enumerate(names):
                    acc["survive"][v] += int(z["success"][k].sum())
                    acc["diverged"][v] += int(z["diverged"][k].sum())
                for k, v in enumerate(["nominal"] + names):
                    acc["seconds"][v] += float(z["seconds"][k])
        if acc["n"]:
            acc["robust_rate"] = acc["robust"] / acc["n"]
        if acc["pairs_full"]:
            acc.update(_attribution(files, names, full_sig))
            acc["grasps_per_s"] = {v: round(acc["n"] / s, 2) for v, s in acc["seconds"].items() if s > 0}
        per_hand[h] = acc
    return per_hand


def write_record(path: Path, per_hand: dict, variants, command: str, n_per_pair: int,
                 report_only: bool = False) -> None:
    names = [v.name for v in variants]
    columns = ["hand", "pairs", "n", "nominal"] + names + ["robust", "robust %"]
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
                         note="survivors per variant among grasps that are nominal successes; "
                              "robust = nominal and every variant"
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
    sig = setting(variants, n_per_pair, a.cascade)
    if not a.report:
        t0 = time.perf_counter()
        for hand, obj, path in pairs(hands, objects):
            s = judge_pair(hand, obj, path, out_dir / hand / f"{obj}.npz", variants, n_per_pair,
                           a.nthread, sig, a.cascade)
            if s is not None:
                print(json.dumps(s), f"[{time.perf_counter() - t0:.0f} s]", flush=True)
    per_hand = aggregate(out_dir, hands, variants, sig)
    for h, acc in per_hand.items():
        print(h, json.dumps({k: acc[k] for k in ("pairs", "n", "nominal", "survive", "robust")}),
              "grasps/s", json.dumps(acc.get("grasps_per_s", {})), flush=True)
    if a.record:
        cmd = "python experiments/robust_judge.py " + " ".join(shlex.quote(x) for x in (argv or sys.argv[1:]))
        write_record(a.record, per_hand, variants, cmd, n_per_pair, report_only=a.report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
