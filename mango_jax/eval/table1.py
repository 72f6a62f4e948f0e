"""Table I (paper Sec. IV-B): the released field model on the test splits, judged by the simulation test.

Per (hand, split, object, seed): ``n_per_object`` grasps by :func:`mango_jax.api.synthesize` (one
compilation per hand), judged by every backend in ``backends`` (MuJoCo C on CPU threads; MJX where a
GPU is), written atomically to ``<out>/<hand>/<split>/<object>_s<seed>.npz``; existing files are
skipped, so a killed run resumes; a judge (backend) or the robust labels asked for later are added to
the finished files (same grasps). Per judge b a file holds ``success_b``, ``penetration_b`` (m, at the
grasp pose), ``displacement_b`` (m, the object's creep over the pushes; files older than 2026-12-25
lack it) and ``sim_seconds_b``. :func:`table` reads them back: success mean +- std over seeds (the
mean over objects per seed), diversity (std of each joint over successes, averaged over joints, rad),
penetration at the predicted pose (mm), synthesis time per grasp and grasps/s.

    python -m mango_jax eval run --out runs/eval [--config.n_per_object=100 --config.seeds=0,1,2]
    python -m mango_jax eval table --out runs/eval [--baseline experiments/results/graspdata_baseline]
"""
from __future__ import annotations

import dataclasses
import io
import json
import time
from pathlib import Path

import jax
import numpy as np

from mango_jax import api, assets, config as config_lib, hands, sim
from mango_jax.assets.fileio import atomic_write
from mango_jax.dataset.candidates import sim_signature, stable_seed
from mango_jax.dataset.grasps import joint_diversity
from mango_jax.eval import records
from mango_jax.hands import handmodel
from mango_jax.optim import RealiseConfig

SPLITS = ("cmap.test", "ycb_novel.test")
# The paper's Table I (Isaac Gym, CMAP data), for orientation only: a different simulator and data.
PAPER_ROWS = {"MANGO-Grasp (paper)": {"cmap.test": (97.59, 84.17), "ycb_novel.test": (89.47, 81.47)},
              "DRO (paper)": {"cmap.test": (87.78, 70.70), "ycb_novel.test": (75.40, 64.90)},
              "TRO (paper)": {"cmap.test": (94.21, 39.33), "ycb_novel.test": (81.23, 24.98)}}


@dataclasses.dataclass(frozen=True)
class EvalConfig:
    splits: tuple[str, ...] = SPLITS
    hands: tuple[str, ...] = ()          # default: seen + unseen hands of the split file
    n_per_object: int = 100              # paper
    seeds: tuple[int, ...] = (0, 1, 2)   # paper: 3 runs
    objects_limit: int = 0               # first N objects per split (0 = all)
    backends: tuple[str, ...] = ("c",)   # judges: "c" and/or "mjx"
    nthread: int = 0                     # MuJoCo C threads (0 = all cores)
    release: str = ""                    # field-model release ("" = the package's)
    robust: bool = False                 # also robust success (nominal and every sim.ROBUST_VARIANTS)
    # Grasps per MJX judging batch (several objects of a hand), run as one compiled call: on an
    # H100 a call of 4,096 on an 8-hull object made 52-76 grasps/s where calls of 1,024 made 9-13
    # (RESULTS, "Protocol v2 on an 8-hull object"); about 1.2 GB of models and data for shadowhand.
    mjx_batch: int = 4096
    realise: RealiseConfig = RealiseConfig()


def eval_hands(cfg: EvalConfig) -> list[str]:
    return list(cfg.hands) or assets.split_hands("seen") + assets.split_hands("unseen")


def result_path(out: Path, hand: str, split: str, obj: str, seed: int) -> Path:
    return Path(out) / hand / split / f"{obj}_s{seed}.npz"


def eval_jobs(cfg: EvalConfig) -> list[tuple[str, str, str, int]]:
    """Every (hand, split, object, seed) of the protocol."""
    return [(h, s, o, seed) for h in eval_hands(cfg) for s in cfg.splits
            for o in assets.split_objects(s)[:cfg.objects_limit or None] for seed in cfg.seeds]


def missing_jobs(cfg: EvalConfig, out: Path, shard: tuple[int, int] = (0, 1)
                 ) -> list[tuple[str, str, str, int]]:
    """The jobs of ``shard`` without a result file in ``out`` (none: nothing to synthesise, no
    release read)."""
    return [j for j in shard_jobs(eval_jobs(cfg), shard) if not result_path(out, *j).is_file()]


def shard_jobs(jobs: list, shard: tuple[int, int] = (0, 1)) -> list:
    """Shard i of n: every n-th job from the i-th. Processes that run the n shards (one per GPU,
    or per host) write disjoint result files; ``eval table`` reads them all afterwards."""
    i, n = shard
    if not (n >= 1 and 0 <= i < n):
        raise ValueError(f"shard {i}/{n}: write I/N with 0 <= I < N (e.g. --shard 0/2 and --shard 1/2)")
    return jobs[i::n]


def add_robust(cfg: EvalConfig, out: Path, jobs: list, progress: bool = True) -> int:
    """Add robust labels (``robust_<backend>``) to result files that lack them; returns how many."""
    from tqdm import tqdm
    n = 0
    for hand, split, obj, seed in tqdm(jobs, disable=not progress, dynamic_ncols=True, desc="robust"):
        path = result_path(out, hand, split, obj, seed)
        with np.load(path) as z:
            arrays = dict(z)
        missing = [b for b in cfg.backends if f"robust_{b}" not in arrays and f"success_{b}" in arrays]
        if not missing or str(arrays["sim_config"]) != sim_signature():
            continue
        for b in missing:
            # the file's nominal labels stand: only the variants run, on its successes
            rr = sim.evaluate_robust(hand, obj, arrays["q"], backend=b, nthread=cfg.nthread or None,
                                     prune="cascade", nominal_success=arrays[f"success_{b}"].astype(bool))
            arrays[f"robust_{b}"] = rr.robust
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        atomic_write(path, buf.getvalue())
        n += 1
    return n


def _judge(cfg: EvalConfig, scene, q: np.ndarray, b: str) -> dict:
    """The result-file arrays of one judge: success, penetration, seconds (and robust labels)."""
    t = time.perf_counter()
    arrays = {}
    if cfg.robust:   # a grasp runs the variants until its first failure (the file keeps only the label)
        rr = sim.evaluate_robust(scene, None, q, backend=b, nthread=cfg.nthread or None, prune="cascade")
        r = rr.nominal
        arrays[f"robust_{b}"] = rr.robust
    else:
        r = sim.evaluate(scene, None, q, backend=b, nthread=cfg.nthread or None)
    arrays.update(_judge_arrays(r, b, time.perf_counter() - t))
    return arrays


def _judge_arrays(r, b: str, seconds: float) -> dict:
    # The displacement [B] (m, inf where the rollout diverged) lets a reader re-threshold a judge's
    # labels without re-simulating (MJX and C differ mostly in how far the object creeps).
    return {f"success_{b}": r.success, f"penetration_{b}": r.penetration.astype(np.float32),
            f"displacement_{b}": r.displacement.astype(np.float32), f"sim_seconds_{b}": np.float64(seconds)}


def _write(path: Path, arrays: dict) -> None:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write(path, buf.getvalue())


def _mjx_groups(items: list, batch: int) -> list[list]:
    """Consecutive runs of items (hand, ..., arrays) of one hand holding about ``batch`` grasps."""
    groups, cur, n = [], [], 0
    for it in items:
        if cur and (it[0] != cur[0][0] or n + len(it[-1]["q"]) > batch):
            groups.append(cur)
            cur, n = [], 0
        cur.append(it)
        n += len(it[-1]["q"])
    return groups + ([cur] if cur else [])


def add_judges(cfg: EvalConfig, out: Path, jobs: list, progress: bool = True,
               deadline: float | None = None) -> int:
    """Judge result files by the backends of ``cfg`` they lack (files fresh from synthesis, or a
    judge added later, e.g. MJX after a C-only pass: the same grasps); returns how many files
    changed. C and robust labels go file by file, first; then MJX (nominal test) judges several
    objects' files of one hand in one batch of about ``cfg.mjx_batch`` grasps (``sim.evaluate_many``)."""
    from tqdm import tqdm
    todo = []
    for job in jobs:
        path = result_path(out, *job)
        with np.load(path) as z:
            missing = [b for b in cfg.backends if f"success_{b}" not in z]
            if missing and str(z["sim_config"]) == sim_signature():
                todo.append((*job, missing, dict(z)))
    changed = set()
    bar = tqdm(total=sum(len(t[4]) for t in todo), disable=not progress, dynamic_ncols=True, desc="judges")
    batched = lambda b: b == "mjx" and not cfg.robust
    # File by file first (C on all cores: on a 16-core GPU host it outpaces MJX on these
    # many-hull objects, whose batches compile per padded shape), so a deadline that stops the
    # MJX batches leaves every file with its C label.
    for hand, split, obj, seed, missing, arrays in todo:
        own = [b for b in missing if not batched(b)]
        if not own:
            continue
        if deadline is not None and time.monotonic() > deadline:
            break
        bar.set_postfix_str(f"{hand} {obj} s{seed}")
        scene = sim.make_scene(hand, obj)
        for b in own:
            arrays.update(_judge(cfg, scene, arrays["q"], b))
            missing.remove(b)
            bar.update(1)
        _write(result_path(out, hand, split, obj, seed), arrays)
        changed.add((hand, split, obj, seed))
    for group in _mjx_groups([t for t in todo if any(batched(b) for b in t[4])], cfg.mjx_batch):
        if deadline is not None and time.monotonic() > deadline:
            break
        t = time.perf_counter()
        one_call = dataclasses.replace(sim.SimConfig(), chunk=cfg.mjx_batch)
        scenes = [sim.make_scene(h, o, one_call) for h, _, o, _, _, _ in group]
        rs = sim.evaluate_many(scenes, [g[-1]["q"] for g in group], backend="mjx")
        per_grasp = (time.perf_counter() - t) / sum(len(g[-1]["q"]) for g in group)
        for (h, sp, o, seed, missing, arrays), r in zip(group, rs):
            arrays.update(_judge_arrays(r, "mjx", per_grasp * len(arrays["q"])))
            missing.remove("mjx")
            _write(result_path(out, h, sp, o, seed), arrays)
            changed.add((h, sp, o, seed))
        bar.update(len(group))
    bar.close()
    return len(changed)


def validate(cfg: EvalConfig) -> EvalConfig:
    """Raise ValueError on a config that cannot run (before anything is written)."""
    for b in cfg.backends:
        if b not in ("c", "mjx"):
            raise ValueError(f"config backends: {b!r} is not 'c' or 'mjx'")
    config_lib.validate_positive(cfg, ("n_per_object",))
    known = set(assets.split_hands("seen")) | set(assets.split_hands("unseen"))
    bad = [h for h in cfg.hands if h not in known]
    if bad:   # before any work: a misspelt hand used to fail on its first job
        raise ValueError(f"config hands: unknown hand(s) {bad}; known: {', '.join(sorted(known))}")
    return cfg


def run(cfg: EvalConfig, out: str | Path, progress: bool = True, deadline: float | None = None,
        shard: tuple[int, int] = (0, 1)) -> dict:
    """Synthesise and judge every missing (hand, split, object, seed) of ``shard`` (i, n: the
    i-th of n disjoint parts, :func:`shard_jobs`); returns counts and times.
    ``deadline`` (time.monotonic()): start no job after it (stats["stopped"] = "deadline")."""
    from tqdm import tqdm
    from mango_jax.train import field as field_train

    out = Path(out)
    validate(cfg)
    jobs = shard_jobs(eval_jobs(cfg), shard)
    todo = missing_jobs(cfg, out, shard)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(out / "config.json", json.dumps(config_lib.config_to_dict(cfg), indent=1) + "\n")
    # Files judged before robust=true was asked for get their robust labels (no new synthesis).
    done_jobs = [j for j in jobs if j not in todo]
    rejudged = add_robust(cfg, out, done_jobs, progress) if cfg.robust else 0
    judged = add_judges(cfg, out, done_jobs, progress, deadline)
    extra = dict(rejudged=rejudged, **({"judged": judged} if judged else {}))
    if deadline is not None and time.monotonic() > deadline:
        extra["stopped"] = "deadline"     # judging may have been cut short too
    if not todo:
        return dict(jobs=len(jobs), done=0, **extra)
    fm = field_train.load_release(cfg.release or field_train.RELEASE)
    synth = jax.jit(api.synthesize, static_argnames=("n", "cfg"))
    rcfg = dataclasses.replace(cfg.realise, field=fm.cfg.fields)
    fm_jit = field_train.for_jit(fm)    # one compilation per hand for releases of one architecture
    stats = dict(jobs=len(jobs), done=0, synth_s=0.0, judge_s=0.0, **extra)
    bar = tqdm(todo, disable=not progress, dynamic_ncols=True, desc="eval")
    cur = (None, None)
    for hand, split, obj, seed in bar:
        if deadline is not None and time.monotonic() > deadline:
            stats["stopped"] = "deadline"
            break
        bar.set_postfix_str(f"{hand} {obj} s{seed}")
        if cur[0] != hand:
            hm = handmodel.hand_model(hand)
            cur = (hand, None)
        if cur[1] != obj:
            d = fm.cfg.data     # the release's primitive set (kind, G, root)
            prims = api.load_primitives(obj, d.objects, d.primitives_g, d.primitives_root or None)
            cur = (hand, obj)
        key = jax.random.fold_in(jax.random.key(seed), stable_seed("eval", hand, obj) % (2**31))
        t = time.perf_counter()
        q, _ = synth(fm_jit, hm, prims, key, n=cfg.n_per_object, cfg=rcfg)
        q = np.asarray(jax.block_until_ready(q))
        t_synth = time.perf_counter() - t
        arrays = dict(q=q.astype(np.float32), synth_seconds=np.float64(t_synth),
                      joint_names=np.asarray(hands.load_hand(hand).joint_names),
                      sim_config=np.asarray(sim_signature()))
        _write(result_path(out, hand, split, obj, seed), arrays)   # judged below, with the rest
        stats["done"] += 1
        stats["synth_s"] += t_synth
    t = time.perf_counter()
    stats["judged"] = stats.get("judged", 0) + add_judges(cfg, out, todo[:stats["done"]], progress, deadline)
    stats["judge_s"] = time.perf_counter() - t
    if deadline is not None and time.monotonic() > deadline:
        stats["stopped"] = "deadline"
    return stats


def _load_files(out: Path, cfg: EvalConfig, hand: str, split: str) -> dict:
    """{(object, seed): the result file's arrays} of the files judged under today's simulation test."""
    sig, files = sim_signature(), {}
    for obj in assets.split_objects(split)[:cfg.objects_limit or None]:
        for seed in cfg.seeds:
            p = result_path(out, hand, split, obj, seed)
            if p.is_file():
                z = np.load(p)
                if str(z["sim_config"]) == sig:
                    files[(obj, seed)] = z
    return files


def _complete(files: dict, objs: list[str], seeds, key: str) -> tuple[list[str], list[int]]:
    """(objects, seeds) a cell averages over for the label ``key``: every object over the seeds
    that every object has (a judge that has reached only some seeds); else, while some object
    still lacks a seed, the objects that have all of them (a run under way)."""
    has = lambda o, s: (o, s) in files and key in files[(o, s)]
    full = [s for s in seeds if all(has(o, s) for o in objs)]
    if full:
        return objs, full
    return [o for o in objs if all(has(o, s) for s in seeds)], list(seeds)


def table(out: str | Path, cfg: EvalConfig | None = None) -> dict:
    """{(hand, split, backend): mean, std, per_seed, diversity, penetration_mm, s_per_grasp,
    n_objects; ``seeds`` where a judge covers only some of cfg.seeds, robust_* where robust labels
    exist}."""
    out = Path(out)
    cfg = cfg or config_lib.config_from_dict(json.loads((out / "config.json").read_text()), EvalConfig)
    res = {}
    for hand in eval_hands(cfg):
        for split in cfg.splits:
            files = _load_files(out, cfg, hand, split)
            all_objs = assets.split_objects(split)[:cfg.objects_limit or None]
            for b in cfg.backends:
                objs, seeds = _complete(files, all_objs, cfg.seeds, f"success_{b}")
                if not objs:
                    continue
                zs = [[files[(o, s)] for s in seeds] for o in objs]
                per_obj = [[float(z[f"success_{b}"].mean()) for z in row] for row in zs]
                # NaN: this seed's file has no robust labels yet (robust is 6 more rollouts a grasp)
                per_obj_r = [[float(z[f"robust_{b}"].mean()) if f"robust_{b}" in z else np.nan for z in row]
                             for row in zs]
                flat = [z for row in zs for z in row]
                qs = [z["q"][z[f"success_{b}"]] for z in flat]
                per_seed = 100 * np.mean(per_obj, axis=0)
                q_ok = np.concatenate(qs) if qs else np.zeros((0, 1))
                robust = {}
                r_ok = ~np.isnan(per_obj_r).any(axis=0)     # robust only over seeds every object has
                if r_ok.any():
                    r_seed = 100 * np.mean(np.asarray(per_obj_r)[:, r_ok], axis=0)
                    robust = dict(robust_mean=float(r_seed.mean()), robust_std=float(r_seed.std()),
                                  robust_per_seed=r_seed.tolist(),
                                  robust_seeds=[s for s, k in zip(seeds, r_ok) if k])
                part = {} if len(seeds) == len(cfg.seeds) else dict(seeds=list(seeds))
                res[(hand, split, b)] = dict(
                    **robust, **part,
                    mean=float(per_seed.mean()), std=float(per_seed.std()), per_seed=per_seed.tolist(),
                    diversity=joint_diversity(q_ok) if len(q_ok) > 1 else float("nan"),
                    penetration_mm=float(np.mean([1e3 * z[f"penetration_{b}"].mean() for z in flat])),
                    s_per_grasp=sum(float(z["synth_seconds"]) for z in flat) / max(sum(len(z["q"]) for z in flat), 1),
                    n_objects=len(objs), n_expected=len(all_objs))
    return res


def judge_agreement(out: str | Path, cfg: EvalConfig | None = None, a: str = "c", b: str = "mjx") -> dict:
    """Judge ``b`` against judge ``a`` on the same grasps (every file both have judged):
    {(hand, split): grasps, seeds, rate_a, rate_b (%), diff (b - a, points), agreement (% of
    grasps with the same label)}; empty unless cfg.backends has both."""
    out = Path(out)
    cfg = cfg or config_lib.config_from_dict(json.loads((out / "config.json").read_text()), EvalConfig)
    if not {a, b} <= set(cfg.backends):
        return {}
    res = {}
    for hand in eval_hands(cfg):
        for split in cfg.splits:
            both = [(k, z) for k, z in _load_files(out, cfg, hand, split).items()
                    if f"success_{a}" in z and f"success_{b}" in z]
            if not both:
                continue
            la = np.concatenate([z[f"success_{a}"] for _, z in both]).astype(bool)
            lb = np.concatenate([z[f"success_{b}"] for _, z in both]).astype(bool)
            res[(hand, split)] = dict(grasps=int(la.size), seeds=sorted({s for (_, s), _ in both}),
                                      files=len(both), rate_a=float(100 * la.mean()), rate_b=float(100 * lb.mean()),
                                      diff=float(100 * (lb.mean() - la.mean())),
                                      agreement=float(100 * (la == lb).mean()))
    return res


def seeds_note(seeds: list[int]) -> str:
    """A cell's suffix when it covers only some of the seeds (robust labels still missing for the rest)."""
    return f" (seed{'s' if len(seeds) > 1 else ''} {','.join(map(str, seeds))})"


def table_rows(res: dict, cfg: EvalConfig, baseline: dict | None = None) -> tuple[list[str], list[list[str]]]:
    """Table I in the paper's layout: columns (split, hand), one row per method x judge, and the
    robust success of each judge where it was measured. Returns (columns, rows of cells)."""
    hands_ = eval_hands(cfg)
    unseen = set(assets.split_hands("unseen"))
    cols = [(s, h) for s in cfg.splits for h in hands_]
    columns = ["method", "judge"] + [f"{s} {h}{' (zero-shot)' if h in unseen else ''}" for s, h in cols]

    def cell(r, key):
        c = f"{r[key + 'mean']:.1f} +- {r[key + 'std']:.1f}"
        if r["n_objects"] != r["n_expected"]:
            c += f" ({r['n_objects']}/{r['n_expected']} obj)"
        seeds = r.get(key + "seeds")
        if seeds is not None and len(seeds) < len(cfg.seeds):
            c += seeds_note(seeds)
        return c

    rows = []
    for b in cfg.backends:
        rows.append(["mango-jax", b] + [cell(res[(h, s, b)], "") if (h, s, b) in res else "-"
                                        for s, h in cols])
        if any("robust_mean" in res.get((h, s, b), {}) for s, h in cols):
            rows.append(["mango-jax", f"{b}, robust"] + [
                cell(res[(h, s, b)], "robust_") if "robust_mean" in res.get((h, s, b), {}) else "-"
                for s, h in cols])
    if baseline:
        rows.append(["optimisation baseline (graspdata)", "c"] + [
            f"{baseline[(h, s)]['mean']:.1f} +- {baseline[(h, s)]['std']:.1f}" if (h, s) in baseline else "-"
            for s, h in cols])
    for name, row in PAPER_ROWS.items():
        cells = []
        for s, h in cols:
            seen_avg, zs = row.get(s, (None, None))
            cells.append(f"{zs:.2f}" if h in unseen and zs is not None else
                         (f"{seen_avg:.2f} (seen avg)" if seen_avg is not None else "-"))
        rows.append([name, "Isaac Gym"] + cells)
    return columns, rows


def detail_rows(res: dict, cfg: EvalConfig) -> tuple[list[str], list[list[str]]]:
    """The other Table I figures per (split, hand, judge): diversity, penetration, synthesis time
    (the files' ``synth_seconds``, compilation included) and its grasps/s."""
    unseen = set(assets.split_hands("unseen"))
    columns = ["split", "hand", "judge", "objects", "success (%)", "robust (%)", "joint diversity (rad)",
               "penetration at q (mm)", "synthesis s/grasp (compilation included)", "grasps/s"]
    rows = []
    for s in cfg.splits:
        for h in eval_hands(cfg):
            for b in cfg.backends:
                r = res.get((h, s, b))
                if r is None:
                    continue
                t = r["s_per_grasp"]
                rows.append([s, h + (" (zero-shot)" if h in unseen else ""), b, f"{r['n_objects']}/{r['n_expected']}",
                             f"{r['mean']:.1f}" + (seeds_note(r["seeds"]) if "seeds" in r else ""),
                             robust_cell(r, cfg),
                             f"{r['diversity']:.3f}", f"{r['penetration_mm']:.2f}", f"{t:.4f}",
                             f"{1 / t:.3g}" if t > 0 else "-"])
    return columns, rows


def robust_cell(r: dict, cfg: EvalConfig) -> str:
    """A detail row's robust success, with the seeds it covers where that is not all of them."""
    if "robust_mean" not in r:
        return "-"
    seeds = r["robust_seeds"]
    return f"{r['robust_mean']:.1f}" + (seeds_note(seeds) if len(seeds) < len(cfg.seeds) else "")


def agreement_rows(agree: dict, cfg: EvalConfig) -> tuple[list[str], list[list[str]]]:
    """MJX against MuJoCo C on the same grasps, per (split, hand): :func:`judge_agreement`."""
    unseen = set(assets.split_hands("unseen"))
    columns = ["split", "hand", "grasps (seeds)", "C (%)", "MJX (%)", "MJX - C (points)", "same label (%)"]
    rows = []
    for s in cfg.splits:
        for h in eval_hands(cfg):
            r = agree.get((h, s))
            if r is not None:
                rows.append([s, h + (" (zero-shot)" if h in unseen else ""),
                             f"{r['grasps']} ({','.join(map(str, r['seeds']))})", f"{r['rate_a']:.1f}",
                             f"{r['rate_b']:.1f}", f"{r['diff']:+.1f}", f"{r['agreement']:.1f}"])
    return columns, rows


def markdown(res: dict, cfg: EvalConfig, baseline: dict | None = None, agree: dict | None = None) -> str:
    """Table I as a markdown table (:func:`table_rows`), then its other figures (:func:`detail_rows`),
    then MJX against C on the same grasps where both judged (:func:`agreement_rows`)."""
    parts = [records.markdown_table(*table_rows(res, cfg, baseline)), records.markdown_table(*detail_rows(res, cfg))]
    if agree:
        parts.append(records.markdown_table(*agreement_rows(agree, cfg)))
    return "\n\n".join(parts)


def plot(res: dict, cfg: EvalConfig, path: str | Path, baseline: dict | None = None) -> dict:
    """:func:`table` drawn as bars (``figures.plot_table1``) beside the paper's MANGO-Grasp row;
    returns the drawn heights."""
    from mango_jax.eval import figures
    name = "MANGO-Grasp (paper)"
    seeds = f"seed{'s' if len(cfg.seeds) > 1 else ''} " + ",".join(map(str, cfg.seeds))
    return figures.plot_table1(res, cfg.splits, eval_hands(cfg), set(assets.split_hands("unseen")), path,
                               baseline=baseline, paper=(name, PAPER_ROWS[name]),
                               title=f"Table I: {cfg.n_per_object} grasps per object, {seeds}, "
                                     f"{cfg.realise.restarts} start(s) per grasp")
