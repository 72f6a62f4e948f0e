"""The training grasp set (host side): rounds of synthesised candidates per (seen hand, train
object) pair, judged by the simulation test, the diverse successes kept.

:func:`make_data` writes ``<grasps>/<hand>/<object>.npz`` (the committed set is the package's
``mango_jax/data/grasps``) from candidates in ``<candidates>/<hand>/<object>.r<k>.npz``
(:mod:`.candidates`); finished pairs are skipped, so an interrupted run resumes.
:func:`load_grasps` reads a grasp set, by default the committed one. Test objects and unseen
hands are never touched (checked).
"""
from __future__ import annotations

import dataclasses
import itertools
import json
import math
import time
from pathlib import Path

import numpy as np

from mango_jax import assets
from mango_jax.assets.fileio import atomic_write
from mango_jax.dataset import robust as robust_lib
from mango_jax.dataset.candidates import (Judge, candidate_path, is_judged, load_npz, npz_bytes,
                                          sim_signature, stable_seed, synth_objects)
from mango_jax.optim import synth as synth_lib

GRASPS_DIR = assets.package_data("grasps")   # the committed grasp set (read only)
DEFAULT_ROOT = assets.DEFAULT_OUT / "graspdata"
TRAIN_SPLIT = "cmap.train"
TEST_SPLITS = ("cmap.test", "ycb_novel.test")


@dataclasses.dataclass(frozen=True)
class DataConfig:
    """Training-set generation. Duplicate thresholds: two grasps are near-duplicates when the
    wrists are within ``dup_trans`` m and ``dup_rot`` rad and every joint within ``dup_joint`` rad."""
    n_candidates: int = 256            # synthesised per round and pair
    max_rounds: int = 16               # rounds per pair until min_per_pair successes
    min_per_pair: int = 100
    max_per_pair: int = 150            # kept per pair (lowest energy first, duplicates dropped)
    objects_per_call: int = 16         # objects synthesised together in one accelerator call
    prefilter_dist: float = 0.0        # > 0: skip simulating candidates with contacts this far (m)
    dup_trans: float = 0.01
    dup_rot: float = 0.15
    dup_joint: float = 0.15
    # keep="robust" (training set v2): a pair is done at min_robust successes that are also robust
    # (sim.ROBUST_VARIANTS) and start at most max_penetration (m) deep, and those are kept first;
    # "nominal": done at min_per_pair successes of the nominal test.
    keep: str = "nominal"
    min_robust: int = 80
    max_penetration: float = 0.01
    seed: int = 0
    synth: synth_lib.SynthConfig = synth_lib.SynthConfig()


def seen_hands() -> list[str]:
    return assets.split_hands("seen")


def check_training_inputs(hands: list[str], objects: list[str]):
    """Raise ValueError if a hand is an unseen one or an object belongs to a test split."""
    from mango_jax.assets.resolve import check_object_names, check_split_hands
    check_split_hands(hands, "seen", "unseen hands are never used for training data or priors; "
                      "pass seen hands only")
    check_object_names(objects)
    test = {o for s in TEST_SPLITS for o in assets.split_objects(s)}
    bad = [o for o in objects if o in test]
    if bad:
        raise ValueError(f"objects {bad} belong to a test split; training data uses "
                         f"{TRAIN_SPLIT} objects only")


def _rotations(q: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation
    return Rotation.from_euler("XYZ", q[:, 3:6]).as_matrix()


def near_duplicate_keep(q: np.ndarray, cfg: DataConfig) -> np.ndarray:
    """Greedy filter: indices [M] of grasps q [N,Q] (in order) with no earlier kept near-duplicate."""
    if len(q) == 0:
        return np.zeros(0, np.int64)
    rot = _rotations(q)
    keep: list[int] = []
    for i in range(len(q)):
        if keep:
            k = np.asarray(keep)
            dt = np.linalg.norm(q[k, :3] - q[i, :3], axis=1)
            cos = (np.einsum("kij,ij->k", rot[k], rot[i]) - 1) / 2
            dr = np.arccos(np.clip(cos, -1, 1))
            dj = np.abs(q[k, 6:] - q[i, 6:]).max(1) if q.shape[1] > 6 else np.zeros(len(k))
            if np.any((dt < cfg.dup_trans) & (dr < cfg.dup_rot) & (dj < cfg.dup_joint)):
                continue
        keep.append(i)
    return np.asarray(keep, np.int64)


def joint_diversity(q: np.ndarray) -> float:
    """Std of each hand joint over grasps q [N,Q], averaged over joints (radians)."""
    return float(np.std(q[:, 6:], axis=0).mean()) if len(q) > 1 else float("nan")


def pair_path(out: Path, hand: str, obj: str) -> Path:
    return Path(out) / hand / f"{obj}.npz"


def _judged_rounds(cand: Path, hand: str, obj: str) -> list[dict]:
    out, r, sig = [], 0, sim_signature()
    while (p := candidate_path(cand, hand, obj, r)).is_file():
        z = load_npz(p)
        if not is_judged(z, sig):
            break
        out.append(z)
        r += 1
    return out


def target(cfg: DataConfig) -> int:
    """Grasps that count (:func:`counted`) a pair needs before it is done."""
    return cfg.min_robust if cfg.keep == "robust" else cfg.min_per_pair


def counted(z: dict, robust: np.ndarray | None, cfg: DataConfig) -> np.ndarray:
    """[n] bool: the judged round's candidates that count towards :func:`target` (successes; with
    keep="robust" also robust and at most max_penetration deep; robust: [n] labels)."""
    ok = np.asarray(z["success"], bool)
    if cfg.keep == "robust":
        ok = ok & robust & (np.asarray(z["penetration"]) <= cfg.max_penetration)
    return ok


def rounds_ahead(n_ok: int, n_judged_rounds: int, cfg: DataConfig) -> int:
    """Rounds to synthesise now for a pair with n_ok counted candidates (:func:`counted`) in
    n_judged_rounds judged rounds: as many as their rate so far says it needs to reach
    :func:`target` (at least one, at most the rounds left). Synthesising them in one go, instead of one round per
    synthesise-judge trip, matters on hosts where the accelerator and the judge are apart.
    Round seeds depend only on (hand, object, round), so the candidates are the same either way."""
    left = cfg.max_rounds - n_judged_rounds
    if n_judged_rounds == 0 or left <= 0:
        return min(1, max(left, 0))
    rate = max(n_ok, 1) / (n_judged_rounds * cfg.n_candidates)   # >= 1 success: no division by 0
    return int(np.clip(math.ceil((target(cfg) - n_ok) / (rate * cfg.n_candidates)), 1, left))


def finalize_pair(hand, obj_name: str, cfg: DataConfig, cand: Path, out: Path,
                  labels: list[np.ndarray] | None = None) -> dict:
    """Keep the diverse successes of every judged round of one pair; write the pair file.
    labels: robust labels [n] per round (keep="robust"; they go into the pair file too)."""
    rounds = _judged_rounds(cand, hand.name, obj_name)
    if not rounds:
        raise FileNotFoundError(f"no judged candidates of {hand.name}/{obj_name} under {cand}")
    skip = ("synth_seconds", "sim_seconds", "sim_config")
    f = {k: np.concatenate([z[k] for z in rounds]) for k in rounds[0] if k not in skip}
    q = f["q"]
    ok = np.nonzero(f["success"])[0]
    # Lowest energy first, so the greedy filter keeps the better of two near-duplicates; with
    # keep="robust" the counted grasps first, so the cap never drops one for a nominal-only one.
    robust = cnt = None
    if cfg.keep == "robust":
        if labels is None or len(labels) != len(rounds):
            raise ValueError(f"keep='robust' needs robust labels for each of the {len(rounds)} rounds")
        robust = np.concatenate(labels)
        cnt = np.concatenate([counted(z, r, cfg) for z, r in zip(rounds, labels)])
        ok = ok[np.lexsort((f["energy"][ok], ~cnt[ok]))]
    else:
        ok = ok[np.argsort(f["energy"][ok], kind="stable")]
    uniq = ok[near_duplicate_keep(q[ok], cfg)]
    keep = uniq[:cfg.max_per_pair]
    stats = dict(hand=hand.name, object=obj_name, n_candidates=int(len(q)), n_success=int(len(ok)),
                 n_simulated=int(f["simulated"].sum()), n_kept=int(len(keep)),
                 n_duplicates=int(len(ok) - len(uniq)), rounds=len(rounds),
                 synth_seconds=round(float(sum(z["synth_seconds"] for z in rounds)), 2),
                 sim_seconds=round(float(sum(z["sim_seconds"] for z in rounds)), 2),
                 diversity=joint_diversity(q[keep]), success_rate=float(len(ok) / len(q)))
    if cnt is not None:
        stats.update(n_counted=int(cnt.sum()), n_kept_counted=int(cnt[keep].sum()))
    arrays = dict(joint_names=np.asarray(hand.joint_names), hand=np.asarray(hand.name),
                  object=np.asarray(obj_name), stats=np.asarray(json.dumps(stats)),
                  config=np.asarray(json.dumps(dataclasses.asdict(cfg))),
                  sim_config=np.asarray(sim_signature()),
                  **{k: v[keep] for k, v in f.items() if k != "simulated"})
    arrays["q"] = arrays["q"].astype(np.float32)
    if robust is not None:
        arrays.update(robust=robust[keep], robust_setting=np.asarray(robust_lib.round_setting()))
    atomic_write(pair_path(out, hand.name, obj_name), npz_bytes(**arrays))
    return stats


def _pair_open(out: Path, hand: str, obj: str, cfg: DataConfig) -> bool:
    """A pair still needs work: no pair file, one judged under another simulation setting, or
    one finalised short of :func:`target` with rounds left (e.g. judged on a CPU host), or
    (keep="robust") one short that was not yet kept from labelled rounds; its candidates are
    reused."""
    p = pair_path(out, hand, obj)
    if not p.is_file():
        return True
    with np.load(p) as z:
        st = json.loads(str(z["stats"]))
        stale = "sim_config" not in z.files or str(z["sim_config"]) != sim_signature()
        n_robust = (int((z["robust"] & (z["penetration"] <= cfg.max_penetration)).sum())
                    if "robust" in z.files else -1)
    if stale:
        return True
    if cfg.keep == "robust":    # short, and rounds left or not yet kept robust-first
        return n_robust < cfg.min_robust and (st["rounds"] < cfg.max_rounds or "n_counted" not in st)
    return st["n_success"] < cfg.min_per_pair and st["rounds"] < cfg.max_rounds


def make_data(hand_names: list[str] | None = None, object_names: list[str] | None = None,
              cfg: DataConfig = DataConfig(), out: Path = DEFAULT_ROOT / "grasps",
              backend: str = "auto", max_minutes: float | None = None,
              cand: Path = DEFAULT_ROOT / "candidates",
              phase: str = "all", nthread: int | None = None,
              robust_dir: Path | None = None) -> list[dict]:
    """Generate the training set, round by round over all pending pairs of a hand.

    Round r synthesises ``n_candidates`` per pair still short of ``min_per_pair`` successes
    (``objects_per_call`` objects per accelerator call) into ``cand/<hand>/<obj>.r<r>.npz``,
    together with the further rounds its success rate says it needs (``rounds_ahead``),
    judges them with the simulation test, and after the last round every pair's diverse
    successes go to ``out/<hand>/<obj>.npz``. Every file is written atomically and existing
    ones are reused, so an interrupted run resumes. phase: 'synth' (candidates only, e.g. on
    a GPU host), 'judge' (simulate and finalise existing candidates) or 'all'.
    keep="robust": a round's nominal successes are also judged under the robust variants
    (``robust_dir/<hand>/<obj>.r<k>.npz``, default ``<cand>_robust``; in every phase, since the
    plan depends on them), and pairs are counted and kept by :func:`counted`.
    """
    from tqdm import tqdm
    from mango_jax import hands as hands_lib
    import jax
    if phase not in ("all", "synth", "judge"):
        raise ValueError(f"phase={phase!r}; valid: 'all', 'synth', 'judge'")
    if cfg.keep not in ("nominal", "robust"):
        raise ValueError(f"config keep={cfg.keep!r}; valid: 'nominal', 'robust'")
    rdir = Path(robust_dir) if robust_dir else Path(str(cand) + "_robust")
    hand_names = hand_names or seen_hands()
    object_names = object_names or assets.split_objects(TRAIN_SPLIT)
    check_training_inputs(hand_names, object_names)
    deadline = None if max_minutes is None else time.time() + 60 * max_minutes
    done = []
    for hn in hand_names:
        pending = [o for o in object_names if _pair_open(out, hn, o, cfg)]
        if not pending:
            print(f"{hn}: all {len(object_names)} pairs done", flush=True)
            continue
        hand = hands_lib.load_hand(hn)
        hg = fn = None
        judge = Judge(hand, backend, cfg.prefilter_dist, nthread)
        n_ok = {o: 0 for o in pending}

        labels = {}     # (object, round) -> robust [n]: a judged round's labels do not change

        def labels_of(o, judged):
            if cfg.keep != "robust":
                return None
            for r, z in enumerate(judged):
                if (o, r) not in labels:
                    labels[o, r] = robust_lib.label_round(
                        z, robust_lib.round_label_path(rdir, hn, o, r), hand, o,
                        pair_path(out, hn, o), nthread=nthread)
            return [labels[o, r] for r in range(len(judged))]

        def n_counted(o):
            judged = _judged_rounds(cand, hn, o)
            labels = labels_of(o, judged) or [None] * len(judged)
            return sum(int(counted(z, r, cfg).sum()) for z, r in zip(judged, labels)), judged

        for rnd in range(cfg.max_rounds):
            jobs = []           # (object, round): this round of every short pair, and the
            for o in pending:   # rounds ahead its success rate so far says it will need
                n_ok[o], judged = n_counted(o)
                if len(judged) != rnd or n_ok[o] >= target(cfg):
                    continue        # done with this round, enough successes, or unjudged
                if phase == "judge":    # every round synthesised so far, in order
                    rs = list(itertools.takewhile(lambda r: candidate_path(cand, hn, o, r).is_file(),
                                                  range(rnd, cfg.max_rounds)))
                else:
                    rs = range(rnd, rnd + rounds_ahead(n_ok[o], rnd, cfg))
                jobs += [(o, r) for r in rs]
            if not jobs:
                continue        # pairs may be at a later round (e.g. judged elsewhere)
            jobs.sort(key=lambda j: j[1])   # round by round: a time limit cuts the far rounds
            names = [o for o, _ in jobs]
            paths = [candidate_path(cand, hn, o, r) for o, r in jobs]
            bar = tqdm(total=len(jobs), desc=f"{hn} round {rnd}", unit="file")
            if phase != "judge":
                if hg is None:
                    hg = synth_lib.hand_geometry(hand, cfg.synth)
                    fn = synth_lib.make_synth_fn(hand, cfg.synth, over_objects=True)
                def keys_of(i):
                    sd = stable_seed(cfg.seed, hn, *jobs[i])
                    return sd, jax.random.split(jax.random.key(sd), cfg.n_candidates)
                on_written = ((lambda i: judge.submit(names[i], paths[i])) if phase == "all"
                              else (lambda i: bar.update()))
                for i, pth in enumerate(paths):   # already synthesised: judge now
                    if pth.is_file() and phase == "all":
                        judge.submit(names[i], pth)
                finished = synth_objects(hand, names, keys_of, paths, cfg.synth, fn, hg,
                                         cfg.objects_per_call, on_written, deadline)
            else:
                for i, pth in enumerate(paths):
                    judge.submit(names[i], pth)
                finished = True
            for o, z in judge.results():
                n_ok[o] = n_counted(o)[0]
                bar.update()
                bar.set_postfix(obj=o.split("+")[-1], ok=f"{int(z['success'].sum())}/{len(z['q'])}")
            bar.close()
            if not finished:
                print("time limit reached; rerun to resume", flush=True)
                return done
            if phase == "synth":
                break           # later rounds depend on the judgement
        if phase == "synth":
            continue
        for o in pending:
            judged = _judged_rounds(cand, hn, o)
            # 'judge' finalises with what was synthesised (no accelerator for more rounds); a
            # later 'all' run reopens pairs left short (see _pair_open).
            complete = len(judged) == cfg.max_rounds or n_ok[o] >= target(cfg)
            unjudged = candidate_path(cand, hn, o, len(judged)).is_file()
            if judged and (complete or (phase == "judge" and not unjudged)):
                st = finalize_pair(hand, o, cfg, cand, out, labels_of(o, judged))
                done.append(st)
                tqdm.write(json.dumps(st))
    return done


def load_grasps(hand: str, out: Path = GRASPS_DIR) -> dict:
    """All stored grasps of a hand: dict(q [N,Q], object [N] names, penetration [N] (m, the
    simulation test's deepest hand-object penetration at q), robust [N] bool or None) and
    per-pair stats."""
    # final files only: a hidden ".name.XXXXXXXX.npz" is the temp file of a killed write
    files = sorted(f for f in (Path(out) / hand).glob("*.npz") if not f.name.startswith("."))
    if not files:
        raise FileNotFoundError(f"no grasps of hand {hand!r} under {out}; run "
                                "`python -m mango_jax data data`")
    qs, objs, pen, stats, rob = [], [], [], [], []
    for f in files:
        z = load_npz(f, ("q", "penetration", "object", "stats"))
        rob.append(z.get("robust"))
        qs.append(z["q"])
        pen.append(z["penetration"])
        objs += [str(z["object"])] * len(z["q"])
        stats.append(json.loads(str(z["stats"])))
    # robust [N] bool where every pair carries the robust labels (dataset.robust), else None
    robust = None if any(r is None for r in rob) else np.concatenate(rob).astype(bool)
    return dict(q=np.concatenate(qs), object=np.asarray(objs), penetration=np.concatenate(pen),
                stats=stats, robust=robust)
