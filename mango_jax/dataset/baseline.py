"""The optimisation baseline on the test splits (host side): the synthesiser as a method, 100
grasps per object and 3 seeds per (seen hand, split), judged by the simulation test and cached
per (hand, split, object) so a killed run resumes; :func:`baseline_table` is its Table I row.
"""
from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from mango_jax import assets
from mango_jax.assets.fileio import atomic_write
from mango_jax.dataset.candidates import Judge, sim_signature, stable_seed, synth_objects
from mango_jax.dataset.grasps import DEFAULT_ROOT, TEST_SPLITS, joint_diversity, seen_hands
from mango_jax.optim import synth as synth_lib


@dataclasses.dataclass(frozen=True)
class BaselineConfig:
    n_per_object: int = 100
    seeds: tuple[int, ...] = (0, 1, 2)
    synth: synth_lib.SynthConfig = synth_lib.SynthConfig()


def baseline_summary(z: dict, cfg: BaselineConfig) -> dict:
    """Per-seed success, successful q (diversity input) and penetration of one judged object."""
    n, q, ok = cfg.n_per_object, z["q"], z["success"]
    sl = [slice(i * n, (i + 1) * n) for i in range(len(cfg.seeds))]
    return dict(success=[float(ok[s].mean()) for s in sl],
                q_success=[q[s][ok[s]].tolist() for s in sl],
                penetration_mm=[float(1e3 * np.nanmean(z["penetration"][s])) for s in sl],
                synth_seconds=float(z["synth_seconds"]), sim_seconds=float(z["sim_seconds"]),
                n=int(len(q)), sim_config=str(z["sim_config"]))


def run_baseline(hand_names=None, splits=TEST_SPLITS, cfg: BaselineConfig = BaselineConfig(),
                 backend: str = "auto", max_minutes: float | None = None,
                 cache: Path = DEFAULT_ROOT / "baseline", objects_limit: int | None = None,
                 cand: Path = DEFAULT_ROOT / "candidates" / "baseline", objects_per_call: int = 8,
                 nthread: int | None = None, phase: str = "all"):
    """The synthesiser as a method: every seed's n_per_object grasps per test object, judged.

    Candidates go to ``cand/<hand>/<split>/<obj>.npz`` (synthesised ``objects_per_call`` objects
    per call, judged on a worker thread meanwhile), summaries to ``cache/<hand>/<split>/<obj>.json``.
    """
    from tqdm import tqdm
    import jax
    from mango_jax import hands as hands_lib
    if phase not in ("all", "synth", "judge"):
        raise ValueError(f"phase={phase!r}; valid: 'all', 'synth', 'judge'")
    deadline = None if max_minutes is None else time.time() + 60 * max_minutes

    def keys_of(o):
        keys = [jax.random.split(jax.random.key(stable_seed("baseline", s, o)), cfg.n_per_object)
                for s in cfg.seeds]
        return np.repeat(np.asarray(cfg.seeds, np.int64), cfg.n_per_object), jax.numpy.concatenate(keys)

    sig = sim_signature()
    for hn in hand_names or seen_hands():
        names, paths, outs = [], [], []
        for split in splits:
            for o in assets.split_objects(split)[:objects_limit]:
                done = cache / hn / split / f"{o}.json"
                if not (done.is_file() and json.loads(done.read_text()).get("sim_config") == sig):
                    names.append(o)
                    paths.append(Path(cand) / hn / split / f"{o}.npz")
                    outs.append(cache / hn / split / f"{o}.json")
        if not names:
            continue
        hand = hands_lib.load_hand(hn)
        judge = Judge(hand, backend, 0.0, nthread)
        bar = tqdm(total=len(names), desc=f"{hn} baseline", unit="obj")

        def collect():
            for i, (o, z) in zip(pending, judge.results()):
                atomic_write(outs[i], json.dumps(baseline_summary(z, cfg)).encode())
                bar.update()
                bar.set_postfix(obj=o.split("+")[-1], ok=f"{int(z['success'].sum())}/{len(z['q'])}")
            pending.clear()

        pending: list[int] = []

        def submit(i):
            if phase != "synth":
                pending.append(i)
                judge.submit(names[i], paths[i])
            else:
                bar.update()
        for i, pth in enumerate(paths):
            if pth.is_file():
                submit(i)
        finished = True
        if phase != "judge":
            hg = synth_lib.hand_geometry(hand, cfg.synth)
            fn = synth_lib.make_synth_fn(hand, cfg.synth, over_objects=True)
            finished = synth_objects(hand, names, lambda i: keys_of(names[i]), paths, cfg.synth,
                                     fn, hg, objects_per_call, submit, deadline)
        collect()
        bar.close()
        if not finished:
            print("time limit reached; rerun to resume", flush=True)
            return


def baseline_table(cache: Path = DEFAULT_ROOT / "baseline", hand_names=None,
                   splits=TEST_SPLITS) -> dict:
    """Per (hand, split): success mean/std over seeds (%), diversity (rad), penetration (mm)."""
    out, sig = {}, sim_signature()
    for hn in hand_names or seen_hands():
        for split in splits:
            files = sorted(f for f in (cache / hn / split).glob("*.json") if not f.name.startswith("."))
            if not files:
                continue
            rs = [r for r in (json.loads(f.read_text()) for f in files)
                  if r.get("sim_config") == sig]   # stale labels are not results
            if not rs:
                continue
            per_seed = np.array([r["success"] for r in rs]).mean(0)  # mean over objects
            qs = [np.asarray(q) for r in rs for q in r["q_success"] if len(q)]
            div = joint_diversity(np.concatenate(qs)) if qs else float("nan")
            out[(hn, split)] = dict(mean=100 * per_seed.mean(), std=100 * per_seed.std(),
                                    per_seed=(100 * per_seed).tolist(), diversity=div,
                                    penetration_mm=float(np.mean([r["penetration_mm"] for r in rs])),
                                    n_objects=len(rs), n_expected=len(assets.split_objects(split)),
                                    synth_seconds=float(sum(r["synth_seconds"] for r in rs)))
    return out
