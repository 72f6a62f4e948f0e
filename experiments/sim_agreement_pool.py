"""MJX against MuJoCo C on a fixed pool of synthesised grasps per hand, with C against C under its
other collider (MPR, ``mjDSBL_NATIVECCD``, as in sim_collider_floor.py) as the agreement floor.

Step 1 (needs the committed graspdata folders): pick the pool and save it compactly (0.3 MB),

    python experiments/sim_agreement_pool.py --pack experiments/results/sim_agreement_pool_grasps.npz

per hand (default 1,200) half training candidates (``results/graspdata_candidates/<hand>/
<obj>.r<k>.npz``, spread evenly over the cmap.train objects) and half the optimisation baseline's
grasps over the test objects (``results/graspdata_candidates/baseline/<hand>/<split>/<obj>.npz``,
all 300 per object, failures included: ``graspdata_baseline/*.json`` keeps only the successes),
drawn without replacement by --seed. Per grasp: hand, object, source, q (float32, NaN past the
hand's nq), file round and row, and the label recorded in the file (-1: none, or stale).

Step 2 (default): judge the pool, per hand and object (one scene per object): MJX (``--chunk``
grasps per compiled call; on a GPU one batch mixes every object of the hand,
``sim.evaluate_many``), C (``--threads``) and C with MPR.

    python experiments/sim_agreement_pool.py --out experiments/results/sim_agreement_pool.json
    python experiments/sim_agreement_pool.py --hands barrett --n 16 --chunk 8 --out /tmp/pool.json

Per hand ``<out>.<hand>.npz`` holds per-grasp success / displacement / diverged / contact count of
the three judges over the hand's whole pool (``done_<judge>`` marks those judged); it and the JSON are
rewritten atomically after every block of objects (``--block``), so a killed or ``--time-limit`` run resumes. The JSON
summarises the done grasps per hand and per source: successes and rates, the MJX - C rate
difference in points, MJX-C and C-MPR agreement (C-MPR also on just the grasps MJX has judged,
the floor MJX-C is held to), the one-sided disagreements, and how many
disagreements are marginal (both displacements within 10 mm of the success threshold) or
bifurcations (the rest).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import time
import zlib
from pathlib import Path

import numpy as np

from mango_jax import assets, dataset, sim
from mango_jax.assets.fileio import atomic_write
from mango_jax.sim import mjx_batch
from mango_jax.dataset.candidates import load_npz, npz_bytes

RESULTS = Path(__file__).resolve().parent / "results"
CANDIDATES = RESULTS / "graspdata_candidates"
SOURCES = ("candidate", "baseline")
JUDGES = ("c", "mjx", "mpr")
PEN_BINS_MM = ((0, 2), (2, 5), (5, 10), (10, 1000))   # penetration at q (C), mm
MARGIN = 0.01          # m: a disagreement is marginal when both displacements are this near the threshold


# ----------------------------------------------------------------------------- pack

def _grasp_files(hand: str, source: int) -> list[tuple[str, int, Path]]:
    """(object, round or -1, path) of a hand's training-candidate (0) or baseline (1) files."""
    out = []
    if source == 0:
        for o in assets.split_objects(dataset.TRAIN_SPLIT):
            r = 0
            while (p := dataset.candidate_path(CANDIDATES, hand, o, r)).is_file():
                out.append((o, r, p))
                r += 1
    else:
        for s in dataset.TEST_SPLITS:   # as dataset.baseline.run_baseline writes them (no helper)
            out += [(o, -1, p) for o in assets.split_objects(s)
                    if (p := CANDIDATES / "baseline" / hand / s / f"{o}.npz").is_file()]
    return out


def _spread(n: int, sizes: np.ndarray, rng) -> np.ndarray:
    """How many of n to take from each of len(sizes) objects: about equally many, capped by size."""
    take = np.zeros(len(sizes), int)
    order = rng.permutation(len(sizes))
    while take.sum() < n and (take < sizes).any():
        for i in order:
            if take.sum() < n and take[i] < sizes[i]:
                take[i] += 1
    return take


def pack(path: Path, n: int, seed: int, hands: list[str]) -> None:
    sig = dataset.sim_signature()
    names, cols = [], {k: [] for k in ("hand", "obj", "source", "q", "round", "row", "rec_success", "rec_disp")}
    hands_done, hand_nq = [], []
    for hand in hands:
        per_source = [_grasp_files(hand, s) for s in (0, 1)]
        if not any(per_source):
            print(f"{hand}: no synthesised grasps; skipped", flush=True)
            continue
        hi, count = len(hands_done), 0
        hands_done.append(hand)
        for src, files in enumerate(per_source):
            want = n // 2 if src == 0 else n - n // 2
            objs = list(dict.fromkeys(o for o, _, _ in files))
            pools = {o: [] for o in objs}
            for o, r, p in files:
                z = load_npz(p, ("q",))
                judged = dataset.is_judged(z, sig)
                m = len(z["q"])
                rec = (np.where(z.get("simulated", np.ones(m, bool)), z["success"], -1) if judged
                       else np.full(m, -1))
                disp = z["displacement"] if judged else np.full(m, np.nan)
                pools[o].append((z["q"], np.full(m, r), np.arange(m), rec, disp))
            pools = {o: [np.concatenate(x) for x in zip(*v)] for o, v in pools.items()}
            rng = np.random.default_rng(dataset.stable_seed("sim_agreement_pool", seed, hand, src))
            take = _spread(want, np.array([len(pools[o][0]) for o in objs]), rng)
            if take.sum() < want:
                print(f"{hand}: only {take.sum()} {SOURCES[src]} grasps (asked {want})", flush=True)
            for o, k in zip(objs, take):
                if not k:
                    continue
                pick = np.sort(rng.choice(len(pools[o][0]), k, replace=False))
                q, rnd, row, rec, disp = (x[pick] for x in pools[o])
                nq, count = q.shape[1], count + k
                if o not in names:
                    names.append(o)
                for key, v in (("hand", hi), ("obj", names.index(o)), ("source", src)):
                    cols[key].append(np.full(k, v))
                for key, v in (("q", q), ("round", rnd), ("row", row), ("rec_success", rec), ("rec_disp", disp)):
                    cols[key].append(v)
        hand_nq.append(nq)
        print(f"{hand}: {count} grasps, nq {nq}", flush=True)
    qmax = max(hand_nq)
    q = np.concatenate([np.pad(x.astype(np.float32), ((0, 0), (0, qmax - x.shape[1])),
                               constant_values=np.nan) for x in cols.pop("q")])
    dtypes = dict(hand=np.int8, obj=np.int16, source=np.int8, round=np.int16, row=np.int16,
                  rec_success=np.int8, rec_disp=np.float32)
    arrays = {k: np.concatenate(v).astype(dtypes[k]) for k, v in cols.items()}
    atomic_write(path, npz_bytes(q=q, hands=np.array(hands_done), objects=np.array(names),
                                 sources=np.array(SOURCES), hand_nq=np.array(hand_nq, np.int16),
                                 meta=json.dumps(dict(n_per_hand=n, seed=seed, rec_sim_config=sig)),
                                 **arrays))
    print(f"wrote {path}: {len(q)} grasps, {path.stat().st_size / 1e6:.2f} MB", flush=True)


# ----------------------------------------------------------------------------- judge

def _done(st: dict, judges=JUDGES) -> np.ndarray:
    """[n] bool: the grasps every one of ``judges`` has judged."""
    return np.all([st[f"done_{j}"] for j in judges], axis=0)


def _block(st: dict, m: np.ndarray, success_dist: float) -> dict:
    """Summary of the grasps of mask m: each judge's rate over the grasps it has judged, each
    comparison over the grasps both judges have (a run with --judges fills some judges first)."""
    dj = {j: m & st[f"done_{j}"] for j in JUDGES}
    n = int((m & _done(st)).sum())
    if not any(d.any() for d in dj.values()):
        return dict(n=0)
    s = {j: st[f"success_{j}"] == 1 for j in JUDGES}
    near = {j: np.abs(st[f"disp_{j}"] - success_dist) <= MARGIN for j in JUDGES}

    def rate(x, w):
        return round(100 * float(x[w].mean()), 2) if w.any() else None

    def dis(a, b):
        w = dj[a] & dj[b]
        x = (s[a] != s[b]) & w
        marg = x & near[a] & near[b]
        return dict(n_both=int(w.sum()), n=int(x.sum()), marginal=int(marg.sum()),
                    bifurcation=int((x & ~marg).sum()),
                    **{f"{a}_holds_{b}_fails": int((s[a] & ~s[b] & w).sum()),
                       f"{b}_holds_{a}_fails": int((s[b] & ~s[a] & w).sum())})

    def agree(a, b, w=None):
        w = dj[a] & dj[b] if w is None else w
        return round(float((s[a] == s[b])[w].mean()), 4) if w.any() else None

    both = dj["mjx"] & dj["c"]
    all3 = both & dj["mpr"]     # the grasps MJX has judged (a partial MJX run), for its floor
    diff = (round(100 * float(s["mjx"][both].mean() - s["c"][both].mean()), 2) if both.any() else None)
    rec, known = st["rec_success"], (st["rec_success"] >= 0) & dj["c"]
    return dict(n=n, judged={j: int(dj[j].sum()) for j in JUDGES},
                success={j: int(s[j][dj[j]].sum()) for j in JUDGES},
                rate_pct={j: rate(s[j], dj[j]) for j in JUDGES},
                rate_pct_where_mjx={j: rate(s[j], all3) for j in JUDGES},
                rate_diff_points_mjx_c=diff, agree_mjx_c=agree("mjx", "c"), agree_c_mpr=agree("c", "mpr"),
                agree_c_mpr_where_mjx=agree("c", "mpr", all3),
                disagree_mjx_c=dis("mjx", "c"), disagree_c_mpr=dis("c", "mpr"),
                diverged={j: int(st[f"diverged_{j}"][dj[j]].sum()) for j in JUDGES},
                c_vs_recorded=dict(n=int(known.sum()), agree=int((rec[known] == s["c"][known]).sum())))


def _summary(st: dict, sources: np.ndarray, cfg, extra: dict) -> dict:
    allm = np.ones(len(st["penetration"]), bool)
    pen = np.nan_to_num(st["penetration"], nan=-1.0)
    out = dict(n_pool=len(allm), **extra, **_block(st, allm, cfg.success_dist),
               by_source={name: _block(st, sources == k, cfg.success_dist) for k, name in enumerate(SOURCES)},
               # does the MJX-C gap grow with the start penetration (synthesised grasps start inside)?
               by_penetration_mm={f"{lo}-{hi}": _block(st, (pen >= lo / 1e3) & (pen < hi / 1e3), cfg.success_dist)
                                  for lo, hi in PEN_BINS_MM})
    if out["n"] and out["agree_mjx_c"] is not None:
        out["meets"] = dict(rate_within_2_points=abs(out["rate_diff_points_mjx_c"]) <= 2,
                            agreement_at_least_c_mpr=out["agree_mjx_c"] >= out["agree_c_mpr_where_mjx"],
                            at_least_1000=out["n"] >= 1000)
    out["seconds"] = {j: round(float(v), 1) for j, v in zip(JUDGES, st["seconds"])}
    out["judged_on"] = {j: str(st[f"device_{j}"]) for j in JUDGES if f"device_{j}" in st}
    return out


def _state(path: Path, n: int, key: str) -> dict:
    """The per-grasp results of a hand's pool: resumed from path when it was made for this pool
    and setting, else empty."""
    if path.is_file():
        z = load_npz(path, ("key",) + tuple(f"done_{j}" for j in JUDGES))
        if str(z["key"]) != key:
            raise SystemExit(f"{path} was judged on another pool or setting; remove it or pick another --out")
        return {k: v for k, v in z.items() if k not in ("pack_index", "source", "obj")}
    st = dict(key=np.array(key), penetration=np.full(n, np.nan, np.float32),
              seconds=np.zeros(len(JUDGES)))
    for j in JUDGES:
        st |= {f"success_{j}": np.full(n, -1, np.int8), f"disp_{j}": np.full(n, np.nan, np.float32),
               f"diverged_{j}": np.zeros(n, bool), f"ncon_{j}": np.full(n, -1, np.int16),
               f"done_{j}": np.zeros(n, bool)}
    return st


def select(src: np.ndarray, n: int | None) -> np.ndarray:
    """--n: the first n/2 of each source in pack order (few objects); None: all. src [n_pool] -> bool mask."""
    sel = np.zeros(len(src), bool)
    for k in range(len(SOURCES)):
        sel[np.flatnonzero(src == k)[:None if n is None else (n + 1 - k) // 2]] = True
    return sel


def judge_hand(pk: dict, hand: str, a, res: dict, out: Path, t0: float) -> bool:
    """Judge a hand's pool object by object; False when the time limit stopped it."""
    import jax
    hi = list(pk["hands"]).index(hand)
    ids = np.flatnonzero(pk["hand"] == hi)
    q = pk["q"][ids, :pk["hand_nq"][hi]].astype(np.float64)
    src, obj = pk["source"][ids], pk["obj"][ids]
    sel = select(src, a.n)
    groups = [np.flatnonzero(sel & (obj == o)) for o in dict.fromkeys(obj[sel])]
    gpu = jax.default_backend() in ("gpu", "cuda", "rocm", "tpu")
    chunk = min(a.chunk or (4096 if gpu else 8), int(sel.sum()))
    cfg = dataclasses.replace(sim.SimConfig(), chunk=chunk, **json.loads(a.override))
    key = f"{zlib.crc32(q.tobytes())} {dataset.sim_signature(cfg)}"
    path = out.with_name(f"{out.stem}.{hand}.npz")
    st = _state(path, len(ids), key)
    st["rec_success"] = pk["rec_success"][ids]
    where = jax.devices()[0].device_kind if gpu else "CPU"
    extra = dict(device=f"{where}, C on {a.threads} threads",
                 mjx_chunk=chunk, override=json.loads(a.override))
    if a.summarise:             # the JSON again from the per-hand file, judging nothing
        if not path.is_file():
            raise SystemExit(f"--summarise: {path} does not exist; judge the pool first")
        res[hand] = _summary(st, src, cfg, {k: res.get(hand, {}).get(k, v) for k, v in extra.items()})
        atomic_write(out, json.dumps(res, indent=1))
        return True
    judges = [j for j in JUDGES if j in a.judges]
    todo = [t for g in groups if len(t := g[~_done(st, judges)[g]])]
    print(f"{hand}: {int(sel.sum())} selected, {int(_done(st)[sel].sum())} done by every judge, "
          f"{len(todo)} objects to go for {','.join(judges)}, MJX chunk {chunk} asked on {jax.default_backend()}",
          flush=True)
    # Blocks of --block objects (default: all), every asked judge on a block, then its results are
    # written; MJX batches mix a block's objects (sim.evaluate_many), so chunks stay full.
    per_block = a.block or len(todo) or 1
    spent = []
    for bi in range(0, len(todo), per_block):
        block = todo[bi:bi + per_block]
        if a.time_limit and time.perf_counter() - t0 + (np.mean(spent) if spent else 0) > a.time_limit:
            print(f"{hand}: time limit; {len(todo) - bi} objects left", flush=True)
            return False
        tg = time.perf_counter()
        names = [str(pk["objects"][obj[g[0]]]) for g in block]
        scenes = [sim.make_scene(hand, n, cfg) for n in names]
        if "mjx" in judges:   # the chunk MJX runs at (capped on a CPU whose jaxlib splits LAPACK calls)
            extra["mjx_chunk"] = mjx_batch.chunk_size(cfg, scenes[0].mjx_model, chunk)
        counts = {}
        for j in judges:
            part = [(sc, g[~st[f"done_{j}"][g]]) for sc, g in zip(scenes, block)]
            part = [(sc, g) for sc, g in part if len(g)]
            if not part:
                continue
            t = time.perf_counter()
            scs, gs = [p[0] for p in part], [p[1] for p in part]
            if j == "mjx":
                rs = sim.evaluate_many(scs, [q[g] for g in gs], backend="mjx")
            else:
                for sc in scs:
                    sim.set_c_collider(sc.mj_model, "mpr" if j == "mpr" else "native")
                rs = sim.evaluate_many(scs, [q[g] for g in gs], backend="c", nthread=a.threads)
            st["seconds"][JUDGES.index(j)] += time.perf_counter() - t
            st[f"device_{j}"] = np.array(f"MJX on {where}" if j == "mjx" else f"C on {a.threads} threads")
            for g, r in zip(gs, rs):
                st[f"success_{j}"][g] = r.success
                st[f"disp_{j}"][g] = r.displacement
                st[f"diverged_{j}"][g] = r.diverged
                st[f"ncon_{j}"][g] = r.contact_count
                st[f"done_{j}"][g] = True
                if j == "c":
                    st["penetration"][g] = r.penetration
            counts[j] = sum(int(r.success.sum()) for r in rs)
        atomic_write(path, npz_bytes(**{k: v for k, v in st.items() if k != "rec_success"},
                                     pack_index=ids, source=src, obj=obj))
        res[hand] = _summary(st, src, cfg, extra)
        atomic_write(out, json.dumps(res, indent=1))
        spent.append(time.perf_counter() - tg)
        n_blk = sum(len(g) for g in block)
        print(f"{hand} objects {bi + 1}-{bi + len(block)}/{len(todo)} ({names[0]}{', ...' if len(block) > 1 else ''}; "
              f"{n_blk} grasps): " + " ".join(f"{j} {c}" for j, c in counts.items())
              + f"  {spent[-1]:.1f} s; done {int(_done(st)[sel].sum())}/{int(sel.sum())}", flush=True)
    return True


def start_from(src: Path, out: Path) -> list[Path]:
    """Copy ``src``'s results named as ``out`` (its JSON and per-hand npz) beside ``out`` where absent."""
    copied = []
    for f in sorted(src.glob(f"{out.stem}.*")):
        if f.suffix in (".json", ".npz") and not (dst := out.with_name(f.name)).exists():
            out.parent.mkdir(parents=True, exist_ok=True)
            atomic_write(dst, f.read_bytes())
            copied.append(dst)
    print(f"start-from {src}: copied {len(copied)} files", flush=True)
    return copied


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--pack", type=Path, default=None, help="pick the pool and write it here, then stop")
    p.add_argument("--grasps", type=Path, default=RESULTS / "sim_agreement_pool_grasps.npz",
                   help="the packed pool (judging)")
    p.add_argument("--per-hand", type=int, default=1200, help="pool size per hand (--pack)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--hands", default=None, help="comma-separated subset (default: every hand packed)")
    p.add_argument("--n", type=int, default=None, help="judge at most n grasps per hand (half per source)")
    p.add_argument("--chunk", type=int, default=None, help="MJX grasps per compiled call "
                   "(default 4096 on a GPU, 8 on a CPU)")
    p.add_argument("--block", type=int, default=0, help="objects judged and written together (0 = all)")
    p.add_argument("--threads", type=int, default=os.cpu_count(), help="MuJoCo C threads")
    p.add_argument("--judges", default=",".join(JUDGES), type=lambda v: v.split(","),
                   help="judges to run now (c, mjx, mpr); the others' results are kept, so C can be "
                   "judged on a CPU and MJX later on a GPU into the same files")
    p.add_argument("--summarise", action="store_true", help="rewrite --out's JSON from its per-hand "
                   "files (e.g. after the summary changed), judging nothing")
    p.add_argument("--override", default="{}", help="JSON SimConfig fields for judging")
    p.add_argument("--time-limit", type=float, default=None, help="seconds: start no object that "
                   "would end past it by the mean object time so far (the first one always runs)")
    p.add_argument("--out", type=Path, default=RESULTS / "sim_agreement_pool.json")
    p.add_argument("--start-from", type=Path, default=None, help="a folder with earlier results of "
                   "the same name (e.g. experiments/results): copied to --out's folder where absent there, "
                   "so judges run elsewhere are kept (the committed C halves, when MJX runs on a GPU)")
    a = p.parse_args(argv)
    if bad := set(a.judges) - set(JUDGES):
        raise SystemExit(f"--judges: unknown {sorted(bad)}; choose from {', '.join(JUDGES)}")
    if a.pack:
        hands = a.hands.split(",") if a.hands else assets.split_hands("seen") + assets.split_hands("unseen")
        pack(a.pack, a.per_hand, a.seed, hands)
        return 0
    t0 = time.perf_counter()
    pk = dict(np.load(a.grasps))
    if a.start_from:
        start_from(a.start_from, a.out)
    res = json.loads(a.out.read_text()) if a.out.is_file() else {}
    packed = [str(h) for h in pk["hands"]]
    hands = a.hands.split(",") if a.hands else packed
    if missing := set(hands) - set(packed):
        raise SystemExit(f"hands {sorted(missing)} are not in {a.grasps} (it has {packed})")
    for hand in hands:
        if not judge_hand(pk, hand, a, res, a.out, t0):
            break
    for hand, r in res.items():
        print(hand, json.dumps({k: r.get(k) for k in ("n", "rate_pct_where_mjx", "rate_diff_points_mjx_c",
                                                       "agree_mjx_c", "agree_c_mpr_where_mjx", "meets")}))
    print(f"wall {time.perf_counter() - t0:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
