"""Robust labels in the grasp set (training set v2, issue 18): every stored grasp judged under the
nominal simulation test and each variant of ``sim.ROBUST_VARIANTS`` (:func:`judge_robust`, one
file per (hand, object) pair, resumable), then merged into the grasp set's pair files as
``robust`` [n] bool and ``robust_setting`` (what they were judged under, :func:`merge_robust`).
The field model's data then keeps the robust grasps (``FieldDataConfig.grasps = "robust"``).

    python -m mango_jax data robust-judge --judged DIR     # or: make robust (both steps)
    python -m mango_jax data robust --judged DIR
"""
from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path

import numpy as np

from mango_jax.assets.fileio import BadFileError, atomic_path, load_npz
from mango_jax.dataset.candidates import sim_signature

# The judge's default variant order with the cascade (a grasp leaves at its first failed
# variant): the most selective first and the most expensive (2 ms step, 2.5 nominal tests) last.
# Any order gives the same labels; this one runs the fewest rollouts on the committed set.
JUDGE_ORDER = ("impratio_1", "hand_hulls", "object_16hulls", "kp_x2", "kp_x0.5", "step_2ms")
PEN_BINS_MM = (0, 2, 4, 6, 10, 1000)


def _variants(variants) -> tuple:
    """Variants given as Variant objects or names of sim.ROBUST_VARIANTS, as Variant objects."""
    from mango_jax.sim import variants as variants_lib
    return tuple(variants_lib.by_name([v])[0] if isinstance(v, str) else v for v in variants)


def judge_setting(variants, per_pair: int = 0, cascade: bool = False) -> str:
    """What a pair file is judged under: the nominal signature, the variants, the subset (first
    ``per_pair`` grasps, 0: all) and the cascade."""
    d = dict(nominal=sim_signature(), variants=[repr(v) for v in variants], per_pair=per_pair)
    if cascade:
        d["cascade"] = True
    return json.dumps(d, sort_keys=True)


def same_labels(a: str, b: str) -> bool:
    """Two settings give the same robust labels: same nominal test, subset and set of variants
    (their order and the cascade change only which rollouts run)."""
    da, db = json.loads(a), json.loads(b)
    return all(da.get(k) == db.get(k) for k in ("nominal", "per_pair")) and \
        sorted(da.get("variants", [])) == sorted(db.get("variants", []))


def q_digest(q: np.ndarray) -> str:
    """Content hash of a pair's grasps q [n, Q] (float32): a label file belongs to these grasps."""
    return hashlib.sha256(np.ascontiguousarray(q, np.float32).tobytes()).hexdigest()[:16]


def grasp_pairs(grasps_dir: Path, hands, objects=None):
    """(hand, object, grasp file) per pair under ``grasps_dir``: every object of each hand, or
    ``objects`` in their order (objects a hand has no file for are left out)."""
    for h in hands:
        files = {f.stem: f for f in sorted((Path(grasps_dir) / h).glob("*.npz"))
                 if not f.name.startswith(".")}
        if not files:
            raise FileNotFoundError(f"no grasps of hand {h!r} under {grasps_dir}")
        for o in (objects or list(files)):
            if o in files:
                yield h, o, files[o]


PER_GRASP = ("nominal_success", "nominal_displacement", "nominal_diverged", "penetration", "robust")
PER_VARIANT = ("success", "displacement", "diverged", "evaluated")       # [V, n]


def _reusable(j: dict | None, sig: str, z: dict, idx: np.ndarray, names: list[str]):
    """Rows of an earlier judge file ``j`` of this pair with the same labels but other grasps (a
    re-kept pair) that judged grasps it still holds, matched by seed and key index: (positions in
    idx, rows of the old file, the old file, its variant rows in ``names`` order) or None."""
    if j is None or "seed" not in z or "key_index" not in z:
        return None
    if not same_labels(str(j["setting"]), sig) or "seed" not in j:
        return None
    # files judged without the cascade ran every variant on every grasp (no "evaluated" then)
    j.setdefault("evaluated", np.ones(j["success"].shape, bool))
    old = {(int(s), int(k)): i for i, (s, k) in enumerate(zip(j["seed"], j["key_index"]))}
    hits = [(p, old[(int(z["seed"][i]), int(z["key_index"][i]))]) for p, i in enumerate(idx)
            if (int(z["seed"][i]), int(z["key_index"][i])) in old]
    if not hits:
        return None
    order = [list(map(str, j["variants"])).index(v) for v in names]
    return np.array([h[0] for h in hits]), np.array([h[1] for h in hits]), j, order


def judge_pair(hand: str, obj: str, grasps_file: Path, out: Path, variants, sig: str,
               per_pair: int = 0, cascade: bool = False, nthread: int | None = None) -> dict | None:
    """Judge one pair's stored grasps (MuJoCo C) into ``out`` (atomically), unless ``out`` holds
    labels of the same setting for these very grasps already (then None). Returns the pair's
    summary. A pair re-kept since (``DataConfig.keep="robust"``) reuses the rows of grasps it
    still holds (same seed and key index) and judges only the others.

    The file: the grasp indices (and seeds, key indices), stored success, the nominal and
    per-variant success / displacement / diverged [V, n], penetration, robust [n], ``evaluated``
    [V, n] (which grasps each variant ran) and the wall seconds of the nominal test and of each
    variant (reused rows count their share of the earlier file's)."""
    from mango_jax import sim
    z = load_npz(grasps_file, ("q",), what="grasp file")
    q = z["q"].astype(np.float32)
    prev = dict(np.load(out)) if out.is_file() else None
    if prev and same_labels(str(prev["setting"]), sig) and str(prev.get("q_digest", "")) == q_digest(q):
        return None
    stored = z["success"].astype(bool) if "success" in z else np.ones(len(q), bool)
    idx = np.arange(len(q)) if per_pair <= 0 else np.arange(min(per_pair, len(q)))
    names, n = [v.name for v in variants], len(idx)
    reuse = _reusable(prev, sig, z, idx, names)
    pos = reuse[0] if reuse else np.zeros(0, int)
    new = np.setdiff1d(np.arange(n), pos)
    parts, seconds = [], np.zeros(len(variants) + 1)
    if len(new):
        r = sim.evaluate_robust(hand, obj, q[idx[new]], backend="c", variants=variants,
                                nthread=nthread, prune="cascade" if cascade else False)
        parts.append((new, dict(
            nominal_success=r.nominal.success, nominal_displacement=r.nominal.displacement,
            nominal_diverged=r.nominal.diverged, penetration=r.nominal.penetration, robust=r.robust,
            success=r.success, displacement=np.stack([x.displacement for x in r.results]),
            diverged=np.stack([x.diverged for x in r.results]), evaluated=r.evaluated)))
        seconds += np.array(r.seconds)
    if reuse:
        _, rows, j, order = reuse
        parts.append((pos, {k: (j[k][order] if k in PER_VARIANT else j[k])[..., rows]
                            for k in PER_GRASP + PER_VARIANT}))
        seconds += np.asarray(j["seconds"]) * len(rows) / len(j["index"])
    cols = {}
    for k in PER_GRASP + PER_VARIANT:
        ref = parts[0][1][k]
        a = np.zeros(ref.shape[:-1] + (n,), ref.dtype)
        for at, d in parts:
            a[..., at] = d[k]
        cols[k] = a
    keys = {k: np.asarray(z[k])[idx] for k in ("seed", "key_index") if k in z}
    with atomic_path(out) as tmp:
        np.savez_compressed(
            tmp, setting=np.array(sig), hand=np.array(hand), object=np.array(obj), index=idx,
            q_digest=np.array(q_digest(q)), stored_success=stored[idx], variants=np.array(names),
            seconds=seconds, **keys, **cols)
    return dict(hand=hand, object=obj, n=n, nominal=int(cols["nominal_success"].sum()),
                robust=int(cols["robust"].sum()), judged=int(len(new)), reused=int(len(pos)),
                seconds=[round(float(x), 1) for x in seconds])


def judge_robust(grasps_dir: Path, judged_dir: Path, hands, objects=None, variants=JUDGE_ORDER,
                 per_pair: int = 0, cascade: bool = True, nthread: int | None = None,
                 progress: bool = True) -> list[dict]:
    """Judge every pair of ``hands`` (``objects``: a subset, in this order) whose file under
    ``judged_dir/<hand>/<object>.npz`` is missing or has other labels. Resumable: a killed run
    loses at most the pair it was on. Returns the summaries of the pairs judged now."""
    from tqdm import tqdm
    variants = _variants(variants)
    if not variants:
        raise ValueError("no variants to judge under; name at least one (sim.ROBUST_VARIANTS)")
    sig = judge_setting(variants, per_pair, cascade)
    todo = list(grasp_pairs(grasps_dir, hands, objects))
    out, t0 = [], time.perf_counter()
    bar = tqdm(todo, desc="robust judge", unit="pair", disable=not progress, dynamic_ncols=True)
    for hand, obj, path in bar:
        bar.set_postfix_str(f"{hand}/{obj}")
        s = judge_pair(hand, obj, path, Path(judged_dir) / hand / f"{obj}.npz", variants, sig,
                       per_pair, cascade, nthread)
        if s is not None:
            out.append(s)
            bar.write(json.dumps(s) + f" [{time.perf_counter() - t0:.0f} s]")
    return out


def round_label_path(robust_dir: Path, hand: str, obj: str, rnd: int) -> Path:
    return Path(robust_dir) / hand / f"{obj}.r{rnd}.npz"


def round_setting(variants=JUDGE_ORDER) -> str:
    """The setting :func:`label_round` judges under (also the pair files' ``robust_setting``)."""
    variants = _variants(variants)
    return judge_setting(variants, 0, cascade=True)


def label_round(z: dict, out: Path, hand, obj: str, pair_file: Path | None = None,
                variants=JUDGE_ORDER, nthread: int | None = None) -> np.ndarray:
    """Robust labels [n] bool of one judged candidate round ``z`` (its nominal failures False),
    kept in ``out`` (atomically; reused while the setting and the round's grasps are the same).
    A nominal success also stored in ``pair_file`` with robust labels of the same setting (same
    seed and key index) takes that label; the others are judged now (MuJoCo C, cascade). Lets
    the data stage count and keep robust grasps per round (``DataConfig.keep = "robust"``)."""
    from mango_jax import sim
    variants = _variants(variants)
    sig, digest = round_setting(variants), q_digest(z["q"])
    out = Path(out)
    if out.is_file():
        with np.load(out) as r:
            if same_labels(str(r["setting"]), sig) and str(r["q_digest"]) == digest:
                return r["robust"].astype(bool)
    n = len(z["q"])
    robust, source = np.zeros(n, bool), np.zeros(n, np.int8)   # 0 nominal failure, 1 pair file, 2 judged
    nominal = np.asarray(z["success"], bool)
    if pair_file is not None and Path(pair_file).is_file():
        p = load_npz(pair_file, ("seed", "key_index"), what="grasp file")
        if "robust" in p and same_labels(str(p.get("robust_setting", "{}")), sig):
            stored = {(int(s), int(k)): bool(r) for s, k, r in zip(p["seed"], p["key_index"], p["robust"])}
            for i in np.nonzero(nominal)[0]:
                key = (int(z["seed"][i]), int(z["key_index"][i]))
                if key in stored:
                    robust[i], source[i] = stored[key], 1
    todo = np.nonzero(nominal & (source == 0))[0]
    t0 = time.perf_counter()
    # per variant, for the grasps judged now: which ran (the cascade stops at a grasp's first
    # failure), success and object displacement (m), so attribution can use round files too
    V = len(variants)
    evaluated, success = np.zeros((V, n), bool), np.zeros((V, n), bool)
    displacement = np.full((V, n), np.nan, np.float32)
    if len(todo):
        r = sim.evaluate_robust(hand, obj, np.asarray(z["q"], np.float32)[todo], backend="c",
                                variants=variants, nthread=nthread, prune="cascade")
        robust[todo], source[todo] = r.robust, 2
        evaluated[:, todo], success[:, todo] = r.evaluated, r.success
        displacement[:, todo] = np.where(r.evaluated, np.stack([x.displacement for x in r.results]), np.nan)
    with atomic_path(out) as tmp:
        np.savez_compressed(tmp, setting=np.array(sig), q_digest=np.array(digest), robust=robust,
                            source=source, seconds=np.array(time.perf_counter() - t0),
                            variants=np.array([v.name for v in variants]), evaluated=evaluated,
                            success=success, displacement=displacement)
    return robust


def _attribution(files, names, sig) -> dict:
    """Which variant costs what: robust over the other variants (leave one out), grasps lost to
    this variant alone, how many variants each grasp fails, failures' displacement (marginal
    20-40 mm or lost >= 0.1 m), from the pair files judged in full."""
    S, N, D = [], [], []
    for f in files:
        with np.load(f) as z:
            if str(z["setting"]) != sig:
                continue
            S.append(z["success"]), N.append(z["nominal_success"]), D.append(z["displacement"])
    S, N, D = np.concatenate(S, 1), np.concatenate(N), np.concatenate(D, 1)
    out = dict(robust_without={}, lost_only_to={}, failures_marginal={}, failures_lost={})
    for k, v in enumerate(names):
        others = N & np.delete(S, k, 0).all(0)
        d = D[k][~S[k]]
        out["robust_without"][v] = int(others.sum())
        out["lost_only_to"][v] = int((others & ~S[k]).sum())
        out["failures_marginal"][v] = int(((d >= 0.02) & (d < 0.04)).sum())
        out["failures_lost"][v] = int((d >= 0.1).sum())
    out["variants_failed_histogram"] = np.bincount((~S).sum(0), minlength=len(names) + 1).tolist()
    return out


def penetration_bands(penetration: np.ndarray, robust: np.ndarray) -> dict:
    """Robust rate per band of initial penetration (the nominal test's, m) and the mean
    penetration of robust and other grasps (mm)."""
    P, rob = 1e3 * np.asarray(penetration), np.asarray(robust, bool)
    b = np.digitize(P, PEN_BINS_MM) - 1
    return dict(
        robust_by_penetration_mm={f"{PEN_BINS_MM[i]}-{PEN_BINS_MM[i + 1]}":
                                  dict(n=int((b == i).sum()), robust=int(rob[b == i].sum()))
                                  for i in range(len(PEN_BINS_MM) - 1)},
        mean_penetration_mm=dict(robust=float(P[rob].mean()) if rob.any() else None,
                                 not_robust=float(P[~rob].mean()) if (~rob).any() else None))


def aggregate_robust(judged_dir: Path, hands, variants, sig: str) -> dict:
    """Per hand: pairs, n, stored and nominal successes, robust (every pair file with the same
    labels as ``sig``) and the robust rate per band of initial penetration; survivors, seconds
    and attribution per variant from the files judged in full (no cascade, ``variants`` in this
    order), ``pairs_full`` of them."""
    names = [v.name for v in variants]
    full_sig = judge_setting(variants, json.loads(sig)["per_pair"], cascade=False)
    per_hand = {}
    for h in hands:
        files = sorted((Path(judged_dir) / h).glob("*.npz"))
        acc = dict(pairs=0, n=0, stored=0, nominal=0, robust=0, survive={v: 0 for v in names},
                   seconds={v: 0.0 for v in ["nominal"] + names},
                   diverged={v: 0 for v in ["nominal"] + names}, pairs_below_half=[], pairs_full=0)
        pen, rob = [], []
        for f in files:
            with np.load(f) as z:
                if not same_labels(str(z["setting"]), sig):
                    continue
                pen.append(z["penetration"]), rob.append(z["robust"])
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
            acc.update(penetration_bands(np.concatenate(pen), np.concatenate(rob)))
        if acc["pairs_full"]:
            acc.update(_attribution(files, names, full_sig))
            acc["grasps_per_s"] = {v: round(acc["n"] / s, 2) for v, s in acc["seconds"].items() if s > 0}
        per_hand[h] = acc
    return per_hand


def judged_labels(judged: Path, hand: str, obj: str, q: np.ndarray) -> tuple[np.ndarray, str]:
    """(robust [n] bool, setting) of one pair with grasps q [n, Q] from the judge's file; raises
    when these grasps were not all judged with the current nominal test."""
    n = len(q)
    path = Path(judged) / hand / f"{obj}.npz"
    fix = (f"judge it: python -m mango_jax data robust-judge --judged {judged} --hands {hand} "
           f"--objects {obj}")
    if not path.is_file():
        raise FileNotFoundError(f"pair {hand}/{obj} has no robust labels ({path} is missing); {fix}")
    z = load_npz(path, ("setting", "index", "robust", "q_digest"), what="robust-judge file")
    setting = str(z["setting"])
    if json.loads(setting).get("nominal") != sim_signature():
        raise BadFileError(f"{path} was judged with another nominal simulation test; {fix}")
    if len(z["index"]) != n or not np.array_equal(z["index"], np.arange(n)):
        raise BadFileError(f"{path} covers {len(z['index'])} of the pair's {n} grasps; {fix}")
    if str(z["q_digest"]) != q_digest(q):
        raise BadFileError(f"{path} was judged on other grasps than the pair file's; {fix}")
    return z["robust"].astype(bool), setting


def merge_robust(judged: Path, grasps_dir: Path, hands: list[str]) -> dict:
    """Write ``robust`` / ``robust_setting`` into every pair file of ``hands`` under ``grasps_dir``
    (atomically, other arrays unchanged). Every pair is checked before the first write.
    Returns {hand: {pairs, n, robust, pairs_below: {object: robust}}} (below 80 robust)."""
    todo, summary = [], {}
    for h, obj, f in grasp_pairs(grasps_dir, hands):
        s = summary.setdefault(h, dict(pairs=0, n=0, robust=0, pairs_below={}))
        z = load_npz(f, ("q",), what="grasp file")
        rob, setting = judged_labels(judged, h, obj, z["q"])
        todo.append((f, z, rob, setting))
        s["pairs"] += 1
        s["n"] += len(rob)
        s["robust"] += int(rob.sum())
        if rob.sum() < 80:
            s["pairs_below"][obj] = int(rob.sum())
    for f, z, rob, setting in todo:
        arrays = {k: z[k] for k in z if k not in ("robust", "robust_setting")}
        with atomic_path(f) as tmp:
            np.savez_compressed(tmp, **arrays, robust=rob, robust_setting=np.asarray(setting))
    return summary
