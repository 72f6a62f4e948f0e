"""Where in the rollout MuJoCo C lets go of the Table I grasps that MJX holds (issue 18 item 5:
MJX holds more often than C; find why, or bound it).

The simulation test keeps the object's centre of mass at the end of the closing phase and of each
of the six pushes (``com [B, 7, 3]`` on both paths). For each hand, on the round objects of the
test splits and as many others (``judge_gap_by_shape.py``'s rule), every grasp of one seed's
files is replayed on the C path (cheap on a CPU); the phase in which the object first leaves
``success_dist`` of its post-closing position and its final displacement say *how* C fails a
grasp that MJX holds: marginally (a few mm past the threshold, a systematic offset between the two
colliders) or by losing the object (a different outcome). An MJX replay of a sample of those
grasps (``--mjx-per-hand``, slow on a CPU) gives MJX's own displacements for the same grasps.
``--multiccd`` also replays every grasp on C with multi-CCD off (``mjDSBL_MULTICCD``: fewer contact
points per geom pair), a check of the reading that more contact points creep less.

    python -m experiments.judge_gap_phases --results experiments/results/table1_v3r4 --seed 0 \\
        --out experiments/results/judge_gap_phases.json
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from judge_gap_by_shape import judged_files, study_args, study_objects  # noqa: E402

from mango_jax import sim  # noqa: E402
from mango_jax.assets.fileio import atomic_write  # noqa: E402

PHASES = ["+x", "+y", "+z", "-x", "-y", "-z"]
# C's final displacement (mm) of a grasp it fails: how far past the 20 mm threshold.
BINS_MM = [0, 20, 30, 50, 100, np.inf]


def phase_displacements(com: np.ndarray) -> np.ndarray:
    """com [B, 7, 3] (after closing, then after each push) -> displacement from the post-closing
    position after each push [B, 6] (m); non-finite rollouts read as inf."""
    d = np.linalg.norm(com[:, 1:] - com[:, :1], axis=-1)
    return np.where(np.isfinite(d), d, np.inf)


def first_exit(disp: np.ndarray, threshold: float) -> np.ndarray:
    """disp [B, 6] -> index of the first push after which the object is past threshold, -1 if none."""
    out = disp > threshold
    return np.where(out.any(1), out.argmax(1), -1)


def replay(scenes, qs, backend: str) -> list[dict]:
    """``sim.evaluate_many`` with its per-phase record: per scene success [B_k], disp [B_k, 6] (m),
    ncon [B_k], final [B_k] (on MJX the scenes share one compiled, stacked rollout)."""
    return [dict(success=r.success, disp=phase_displacements(r.com), ncon=r.contact_count, final=r.displacement)
            for r in sim.evaluate_many(scenes, qs, backend)]


def describe(disp: np.ndarray, final: np.ndarray, ncon: np.ndarray, threshold: float) -> dict:
    """How a set of failed grasps failed: final displacement bins, the push that first moved the
    object past the threshold, and how many ended without contact."""
    mm = 1e3 * np.asarray(final, float)
    hist = np.histogram(np.minimum(mm, 1e9), bins=BINS_MM)[0]
    ex = first_exit(disp, threshold)
    return dict(n=int(len(final)),
                final_mm_bins={f"{lo:g}-{hi:g}": int(c) for lo, hi, c in zip(BINS_MM[:-1], BINS_MM[1:], hist)},
                median_final_mm=round(float(np.median(mm)), 1) if len(mm) else None,
                first_exit={p: int((ex == i).sum()) for i, p in enumerate(PHASES)} | {"none": int((ex < 0).sum())},
                no_contact_at_end=int((ncon == 0).sum()))


def multiccd_study(results: Path, hand: str, objs: list[tuple[str, bool]], seed: int) -> dict:
    """C with and without multi-CCD on every grasp of the hand's files on objs, round objects and
    the others apart: success rate, contacts at the end, median displacement of the grasps in contact."""
    out = {}
    for rnd in (True, False):
        acc = {"default": [], "multiccd_off": []}
        for obj, is_round, z in judged_files(results, hand, objs, seed):
            if is_round != rnd:
                continue
            q = z["q"].astype(np.float64)
            for name in acc:
                sc = sim.make_scene(hand, obj)
                if name == "multiccd_off":
                    sc.mj_model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_MULTICCD)
                acc[name].append(replay([sc], [q], "c")[0])
        key = "round" if rnd else "other"
        out[key] = {}
        for name, rs in acc.items():
            succ, ncon, fin = (np.concatenate([r[k] for r in rs]) for k in ("success", "ncon", "final"))
            held = ncon > 0
            out[key][name] = dict(grasps=int(len(succ)), rate=round(100 * float(succ.mean()), 1),
                                  contacts_at_end=round(float(ncon[held].mean()), 2),
                                  median_mm_in_contact=round(1e3 * float(np.median(fin[held])), 1))
        print(json.dumps({"hand": hand, "multiccd": {key: out[key]}}), flush=True)
    return out


def hand_study(results: Path, hand: str, objs: list[tuple[str, bool]], seed: int, mjx_n: int,
               rng: np.random.Generator) -> dict:
    """C replay of every grasp of the hand's files on objs; MJX replay of mjx_n MJX-only grasps."""
    rows, picks = [], []
    for obj, is_round, z in judged_files(results, hand, objs, seed):
        sc = sim.make_scene(hand, obj)
        t0 = time.time()
        r = replay([sc], [z["q"].astype(np.float64)], "c")[0]
        stored_c, stored_m = z["success_c"].astype(bool), z["success_mjx"].astype(bool)
        rows.append(dict(object=obj, round=is_round, q=z["q"], reproduced=int((r["success"] == stored_c).sum()),
                         n=len(stored_c), c=r, stored_c=stored_c, stored_m=stored_m))
        only = np.flatnonzero(stored_m & ~stored_c)
        picks += [(len(rows) - 1, sc, k) for k in only]
        print(f"{hand} {obj}: {len(stored_c)} grasps, C {time.time() - t0:.1f} s, "
              f"labels reproduced {rows[-1]['reproduced']}/{len(stored_c)}, MJX only {len(only)}", flush=True)
    out = dict(reproduced=sum(r["reproduced"] for r in rows), grasps=sum(r["n"] for r in rows))
    thr = sim.SimConfig().success_dist
    for rnd in (True, False):
        sel = [r for r in rows if r["round"] == rnd]
        if not sel:
            continue
        cat = {k: np.concatenate([r["c"][k] for r in sel]) for k in ("disp", "final", "ncon", "success")}
        sc_, sm = np.concatenate([r["stored_c"] for r in sel]), np.concatenate([r["stored_m"] for r in sel])
        only = sm & ~sc_
        key = "round" if rnd else "other"
        out[key] = dict(
            grasps=int(len(sc_)), c_rate=round(100 * float(sc_.mean()), 1), mjx_rate=round(100 * float(sm.mean()), 1),
            # C's rate if its threshold were looser: how much of the gap is displacement just past 20 mm
            c_rate_at_mm={str(t): round(100 * float(((cat["final"] < t / 1e3) & (cat["ncon"] > 0)).mean()), 1)
                          for t in (20, 30, 50, 100)},
            mjx_only=describe(cat["disp"][only], cat["final"][only], cat["ncon"][only], thr),
            c_failures=describe(cat["disp"][~sc_], cat["final"][~sc_], cat["ncon"][~sc_], thr))
    if mjx_n and picks:
        sub = [picks[i] for i in np.sort(rng.choice(len(picks), min(mjx_n, len(picks)), replace=False))]
        by_obj: dict[int, list[int]] = {}
        for ri, _, k in sub:
            by_obj.setdefault(ri, []).append(k)
        scenes = [next(s for i, s, _ in sub if i == ri) for ri in by_obj]
        qs = [rows[ri]["q"][ks].astype(np.float64) for ri, ks in by_obj.items()]
        t0 = time.time()
        rs = replay(scenes, qs, "mjx")
        disp, final, succ = ([r[k] for r in rs] for k in ("disp", "final", "success"))
        cfin = [rows[ri]["c"]["final"][ks] for ri, ks in by_obj.items()]
        disp, final, succ, cfin = map(np.concatenate, (disp, final, succ, cfin))
        out["mjx_replay"] = dict(n=int(len(succ)), reproduced=int(succ.sum()), seconds=round(time.time() - t0, 1),
                                 mjx_final_mm=[round(1e3 * float(x), 1) for x in final],
                                 c_final_mm=[round(1e3 * float(x), 1) if np.isfinite(x) else None for x in cfin],
                                 mjx_max_push_mm=[round(1e3 * float(x), 1) for x in disp.max(1)])
        print(json.dumps({"hand": hand, "mjx_replay": {k: out["mjx_replay"][k] for k in ("n", "reproduced", "seconds")}}),
              flush=True)
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    study_args(ap)
    ap.add_argument("--mjx-per-hand", type=int, default=0, help="MJX-only grasps replayed on MJX per hand")
    ap.add_argument("--multiccd", action="store_true", help="only the C multi-CCD on/off comparison")
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args(argv)
    rnd, other, objs, hands = study_objects(a)
    res = {}
    for h in hands:
        if a.multiccd:
            res[h] = multiccd_study(a.results, h, objs, a.seed)
        else:
            res[h] = hand_study(a.results, h, objs, a.seed, a.mjx_per_hand, np.random.default_rng(a.seed))
            print(json.dumps({"hand": h, **{k: v for k, v in res[h].items() if k != "mjx_replay"}}), flush=True)
        if a.out:      # after every hand, so a cut run keeps what it measured
            atomic_write(a.out, json.dumps(dict(seed=a.seed, round_objects=rnd, other_objects=other,
                                                hands=res), indent=1))


if __name__ == "__main__":
    main()
