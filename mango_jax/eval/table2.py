"""Table II (paper Sec. IV-D): every ablation variant trained and evaluated like the full model.

One shared training config (same data, schedule and seeds; by default the Table I release's) and
one shared evaluation config (Table I's protocol and judges); each variant applies its overrides
(:mod:`mango_jax.eval.ablations`). :func:`run` does what is missing, variant by variant: train
(resumable workdir), export the release, evaluate it with the Table I driver (resumable files).
:func:`table` reads it all back: success per split (seen-hand average and each unseen hand, mean
+- std over seeds, nominal and robust where judged), training time, the final validation L_reg and
contact-pair field error, the realisation oracle where one was run, and the paper's numbers.

Layout of ``out``::

    config.json                 AblationConfig
    <variant>/train/            field-model workdir (checkpoints, metrics.jsonl)
    <variant>/train_runs.jsonl  one row per training invocation (wall_s, steps, device)
    <variant>/release.msgpack   exported once training has finished
    <variant>/eval/             Table I result files of the release
    <variant>/oracle.json       optional: experiments/realise_oracle.py --variant <variant>
    table2.md, table2.json, curves.png (or the --figure file instead)

    python -m mango_jax ablations run --out runs/ablations [--variants full,euclidean] [--config.KEY=V]
    python -m mango_jax ablations table --out runs/ablations [--markdown F --record F --figure F]
"""
from __future__ import annotations

import dataclasses
import datetime
import json
import shutil
import time
from pathlib import Path

import numpy as np

from mango_jax import assets, config as config_lib
from mango_jax.assets.fileio import atomic_write
from mango_jax.eval import ablations as A, figures
from mango_jax.eval import table1
from mango_jax.train import field as field_train


@dataclasses.dataclass(frozen=True)
class AblationConfig:
    """train: the config every variant starts from (the full model's); eval: the shared Table I
    protocol; full_release: use this release as the full variant's instead of training it."""
    train: field_train.FieldTrainConfig = field_train.FieldTrainConfig()
    eval: table1.EvalConfig = table1.EvalConfig(backends=("c", "mjx"))
    full_release: str = ""


# Eval keys whose change keeps finished results valid: more files or judges, or speed only.
_EVAL_FREE = {"splits", "hands", "seeds", "objects_limit", "backends", "nthread", "robust", "release"}
# What must match the full model for the base training config to be a fair base.
_FULL_KEYS = {"fields": "mahalanobis", "encoder": "full", "data.objects": "gaussians", "data.primitives_g": 0,
              "data.sigma_floor": 0.0}


def variant_dir(out: Path, name: str) -> Path:
    return Path(out) / name


def release_path(out: Path, name: str) -> Path:
    return variant_dir(out, name) / "release.msgpack"


# ------------------------------------------------------------------------------------ config

def schedule_from(release: str | Path) -> field_train.FieldTrainConfig:
    """The training config of a release (e.g. Table I's), its per-invocation settings (time
    limit, logging) at their defaults: the base every variant is trained with."""
    import flax.serialization
    blob = flax.serialization.msgpack_restore(Path(release).read_bytes())
    if not isinstance(blob, dict) or blob.get("format") != field_train.FORMAT:
        raise ValueError(f"{release} is not a {field_train.FORMAT} release")
    cfg = field_train.saved_config(json.loads(blob["config"]))
    d = field_train.FieldTrainConfig()
    return dataclasses.replace(cfg, time_limit_s=d.time_limit_s, log_every=d.log_every)


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        out.update(_flat(v, f"{prefix}{k}.") if isinstance(v, dict) else {prefix + k: v})
    return out


def protected_changes(old: AblationConfig, new: AblationConfig) -> list[str]:
    """Dotted keys that differ between two configs and would invalidate finished work."""
    a = _flat(json.loads(json.dumps(config_lib.config_to_dict(old))))
    b = _flat(json.loads(json.dumps(config_lib.config_to_dict(new))))
    free = {f"train.{k}" for k in field_train._RESUMABLE} | {f"eval.{k}" for k in _EVAL_FREE}
    return sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k) and k not in free)


def resolve_config(out: str | Path, overrides: dict | None = None,
                   schedule: str | Path | None = None) -> AblationConfig:
    """The run's config: the one saved in ``out`` (or a new one, its training config taken from
    ``schedule``, a release) with ``overrides``; a change that would invalidate finished work
    raises ValueError."""
    path = Path(out) / "config.json"
    saved = config_lib.config_from_dict(json.loads(path.read_text()), AblationConfig) if path.is_file() else None
    cfg = saved or AblationConfig()
    if saved is None and schedule:
        cfg = dataclasses.replace(cfg, train=schedule_from(schedule))
    cfg = config_lib.apply_overrides(cfg, overrides or {})
    if saved is not None:
        diff = protected_changes(saved, cfg)
        if diff:
            raise ValueError(f"{out} holds ablations run with another config (differs in {diff}); "
                             "keep its settings or pass a new --out")
    validate(cfg)
    return cfg


def validate(cfg: AblationConfig) -> AblationConfig:
    flat = _flat(config_lib.config_to_dict(cfg.train))
    bad = {k: flat[k] for k, want in _FULL_KEYS.items() if flat[k] != want}
    if bad:
        raise ValueError(f"the base training config must be the full model's; it has {bad}")
    field_train.validate(cfg.train)
    table1.validate(cfg.eval)
    return cfg


# ------------------------------------------------------------------------------------ run

def check_primitives(cfg: AblationConfig, variants: list[A.Variant]) -> None:
    """Raise FileNotFoundError naming the fit command when a variant's primitive set is missing."""
    objects = A.needed_objects(cfg.train, cfg.eval)
    root = cfg.train.data.primitives_root or None
    for v in variants:
        miss = A.missing_primitives(v, objects, root)
        if miss:
            raise FileNotFoundError(f"variant {v.name}: no {v.objects} primitives at G={v.g} for {len(miss)} "
                                    f"objects ({', '.join(miss[:3])}...); fit them: {A.fit_command(v, miss, root)}")


def train_variant(cfg: AblationConfig, out: Path, v: A.Variant, deadline: float | None = None,
                  reserve_s: float = 60.0, progress: bool = True) -> dict | None:
    """Train (or resume) ``v``; export its release once finished. Returns the training summary,
    or None when less than a minute would be left before ``deadline`` (time.monotonic())."""
    import jax
    tcfg = A.train_config(v, cfg.train)
    if deadline is not None:
        left = deadline - time.monotonic() - reserve_s
        if left < 60:
            return None
        tcfg = dataclasses.replace(tcfg, time_limit_s=min(tcfg.time_limit_s or left, left))
    d = variant_dir(out, v.name)
    summary = field_train.train(tcfg, d / "train", progress=progress)
    dev = jax.devices()[0]
    row = dict(summary, variant=v.name, device=getattr(dev, "device_kind", dev.platform),
               n_devices=jax.local_device_count(), date=datetime.datetime.now().isoformat(timespec="seconds"))
    with open(d / "train_runs.jsonl", "a") as f:
        f.write(json.dumps(row) + "\n")
    if summary["step"] >= summary["total_steps"]:
        field_train.export_release(d / "train", release_path(out, v.name))
    return summary


PHASES = ("all", "train", "eval")


def run(cfg: AblationConfig, out: str | Path, variants: list[str] | str | None = None,
        deadline: float | None = None, progress: bool = True, reserve_s: float = 60.0,
        phase: str = "all") -> dict:
    """Train, export and evaluate every selected variant that lacks it, in registry order;
    stops at ``deadline`` (time.monotonic()). ``phase`` "train" only trains and exports (every
    release first, e.g. on a short budget), "eval" only evaluates the releases there.
    Returns {variant: status}."""
    out = Path(out)
    if phase not in PHASES:
        raise ValueError(f"phase {phase!r}; valid: {PHASES}")
    validate(cfg)
    vs = A.select(variants)
    ev_dir = lambda v: variant_dir(out, v.name) / "eval"
    # every variant with work left must have its primitives before any of them trains
    check_primitives(cfg, [v for v in vs if table1.missing_jobs(A.eval_config(v, cfg.eval, ""), ev_dir(v))])
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(out / "config.json", json.dumps(config_lib.config_to_dict(cfg), indent=1) + "\n")
    status = {}
    for v in vs:
        rel = release_path(out, v.name)
        ecfg = A.eval_config(v, cfg.eval, rel)
        ev = ev_dir(v)
        # a variant judged in full needs no release (results copied without it are final)
        if not rel.is_file() and table1.missing_jobs(ecfg, ev):
            if phase == "eval":
                status[v.name] = "not trained"
                continue
            if v.name == "full" and cfg.full_release:
                if not Path(cfg.full_release).is_file():
                    raise FileNotFoundError(f"config full_release={cfg.full_release!r} is not a file")
                variant_dir(out, v.name).mkdir(parents=True, exist_ok=True)
                shutil.copyfile(cfg.full_release, rel)
            else:
                s = train_variant(cfg, out, v, deadline, reserve_s, progress)
                if not rel.is_file():
                    status[v.name] = "training: no time left" if s is None else \
                        f"training: step {s['step']} of {s['total_steps']} ({s['stopped']})"
                    break
        if phase == "train":
            status[v.name] = "trained"
            continue
        stats = table1.run(ecfg, ev, progress=progress, deadline=deadline)
        status[v.name] = "eval stopped at the deadline" if stats.get("stopped") else "done"
        print(f"ablations: {v.name}: {status[v.name]} {json.dumps(stats)}", flush=True)
        if stats.get("stopped"):
            break
    return status


# ------------------------------------------------------------------------------------ table

def read_jsonl(path: Path) -> list[dict]:
    if not Path(path).is_file():
        return []
    rows = []
    for line in Path(path).read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:      # a torn last line of a killed run
            continue
    return rows


def training_stats(out: Path, name: str) -> dict:
    """Training time and speed summed over invocations, the validation curve and its last point."""
    d = variant_dir(out, name)
    runs = read_jsonl(d / "train_runs.jsonl")
    metrics = read_jsonl(d / "train" / "metrics.jsonl")
    curve = [dict(step=r["step"], epoch=r.get("epoch"), **{k: r["val"]["all"][k] for k in
                                                          ("l_reg", "l_reg_prior", "kl", "contact_err")})
             for r in metrics if "val" in r]
    sps = [r["steps_per_s"] for r in runs if r.get("steps_per_s")]
    last = runs[-1] if runs else {}
    return dict(wall_s=sum(r.get("wall_s", 0.0) for r in runs) if runs else None,
                steps_per_s=float(np.median(sps)) if sps else None, invocations=len(runs),
                step=last.get("step"), total_steps=last.get("total_steps"),
                devices=sorted({r.get("device", "?") for r in runs}), curve=curve,
                final_val=curve[-1] if curve else None)


def _avg(res: dict, hands_: list[str], split: str, b: str, key: str) -> dict | None:
    """Mean over ``hands_`` per seed, then mean +- std over seeds (the paper's Avg.); key "" for
    nominal success, "robust_" for robust. None when no hand has it."""
    rows = [res[(h, split, b)] for h in hands_ if f"{key}per_seed" in res.get((h, split, b), {})]
    if not rows:
        return None
    vals, subset = [r[f"{key}per_seed"] for r in rows], None
    if key:   # robust labels may cover fewer seeds than the nominal ones: the seeds every hand has
        common = sorted(set.intersection(*(set(r[f"{key}seeds"]) for r in rows)))
        if not common:
            return None
        vals = [[r[f"{key}per_seed"][r[f"{key}seeds"].index(s)] for s in common] for r in rows]
        subset = common if len(common) < len(rows[0]["per_seed"]) else None
    seeds = np.mean(np.asarray(vals, float), axis=0)
    full = all(r["n_objects"] == r["n_expected"] for r in rows) and len(rows) == len(hands_)
    return dict(mean=float(seeds.mean()), std=float(seeds.std()), per_seed=seeds.tolist(),
                n_hands=len(rows), of_hands=len(hands_), complete=full, seeds_subset=subset)


def oracle_summary(out: Path, name: str) -> dict | None:
    """Mean over hands of the realisation oracle's success and keypoint error (oracle.json)."""
    p = variant_dir(out, name) / "oracle.json"
    if not p.is_file():
        return None
    rec = json.loads(p.read_text())
    rec = rec[-1] if isinstance(rec, list) else rec
    hs = rec.get("hands", [])
    succ = [h["sim"]["success_rate"] for h in hs if "sim" in h]
    return dict(success=100 * float(np.mean(succ)) if succ else None,
                success_q_star=100 * float(np.mean([h["sim"]["success_rate_q_star"] for h in hs if "sim" in h]))
                if succ else None,
                kp_err_mm=float(np.mean([h["kp_err_mm"]["mean"] for h in hs])) if hs else None,
                n_per_hand=hs[0]["n"] if hs else None, hands=[h["hand"] for h in hs])


def table(out: str | Path, cfg: AblationConfig | None = None) -> dict:
    """Everything Table II shows, per variant present in ``out`` (registry order)."""
    out = Path(out)
    cfg = cfg or config_lib.config_from_dict(json.loads((out / "config.json").read_text()), AblationConfig)
    seen, unseen = assets.split_hands("seen"), assets.split_hands("unseen")
    result = {}
    for v in A.VARIANTS.values():
        d = variant_dir(out, v.name)
        if not d.is_dir():
            continue
        tcfg = A.train_config(v, cfg.train)
        ev = d / "eval"
        res = table1.table(ev) if (ev / "config.json").is_file() else {}
        ecfg = (config_lib.config_from_dict(json.loads((ev / "config.json").read_text()), table1.EvalConfig)
                if (ev / "config.json").is_file() else cfg.eval)
        summary = {}
        for split in ecfg.splits:
            for b in ecfg.backends:
                for key in ("", "robust_"):
                    cell = {"seen_avg": _avg(res, seen, split, b, key)}
                    for u in unseen:
                        cell[u] = _avg(res, [u], split, b, key)
                    s_pg = [res[(h, split, b)]["s_per_grasp"] for h in seen + unseen if (h, split, b) in res]
                    cell["s_per_grasp"] = float(np.mean(s_pg)) if s_pg else None
                    summary[f"{split}|{b}|{key.rstrip('_') or 'nominal'}"] = cell
        result[v.name] = dict(description=v.description, objects=v.objects, g=v.g, fields=tcfg.fields,
                              encoder=tcfg.encoder, paper=v.paper, train=training_stats(out, v.name),
                              released=release_path(out, v.name).is_file(), summary=summary,
                              oracle=oracle_summary(out, v.name),
                              eval={"|".join(k): r for k, r in res.items()})
    return dict(variants=result, splits=list(cfg.eval.splits), backends=list(cfg.eval.backends),
                seen=seen, unseen=unseen)


def _cell(c: dict | None) -> str:
    if not c:
        return "-"
    s = f"{c['mean']:.1f} +- {c['std']:.1f}"
    if c.get("seeds_subset"):
        s += table1.seeds_note(c["seeds_subset"])
    if c["n_hands"] < c["of_hands"]:
        return s + f" ({c['n_hands']}/{c['of_hands']} hands)"
    return s if c["complete"] else s + " (partial objects)"


def table_rows(t: dict) -> tuple[list[str], list[list[str]]]:
    """Table II: one row per variant x judge (nominal, robust where judged); success columns per
    split (seen avg, each unseen hand), then cost and diagnostics on the variant's first row."""
    cols = [(s, h) for s in t["splits"] for h in ["seen_avg"] + t["unseen"]]
    columns = (["variant", "judge"] + [f"{s} {'seen avg' if h == 'seen_avg' else h + ' (zero-shot)'}"
                                       for s, h in cols]
               + ["train (min)", "steps/s", "final val L_reg", "val contact err", "s/grasp", "oracle (C)"]
               + [f"paper {s} (seen avg / zero-shot)" for s in t["splits"]])
    rows = []
    for name, v in t["variants"].items():
        first = True
        # before any judge (a synthesis-only pass) one row still shows the training columns
        for b in t["backends"] or ["-"]:
            for key in ("nominal", "robust"):
                cells = [v["summary"].get(f"{s}|{b}|{key}", {}).get(h) for s, h in cols]
                if key == "robust" and not any(cells):
                    continue
                judge = b if key == "nominal" else f"{b}, robust"
                tail = [""] * (6 + len(t["splits"]))
                if first:
                    tr, fv, o = v["train"], v["train"]["final_val"], v["oracle"]
                    s_pg = [v["summary"].get(f"{s}|{b}|nominal", {}).get("s_per_grasp") for s in t["splits"]]
                    s_pg = [x for x in s_pg if x is not None]
                    tail = [f"{tr['wall_s'] / 60:.1f}" if tr["wall_s"] else "-",
                            f"{tr['steps_per_s']:.1f}" if tr["steps_per_s"] else "-",
                            f"{fv['l_reg']:.4f} ({v['fields'][:4]})" if fv else "-",
                            f"{fv['contact_err']:.3g}" if fv else "-",
                            f"{np.mean(s_pg):.3f}" if s_pg else "-",
                            f"{o['success']:.1f}" if o and o.get("success") is not None else "-"]
                    tail += [(" / ".join(f"{x:.2f}" for x in v["paper"][s]) if s in v["paper"] else "-")
                             for s in t["splits"]]
                rows.append([name if first else "", judge] + [_cell(c) for c in cells] + tail)
                first = False
    return columns, rows


def ordering_notes(t: dict) -> list[str]:
    """Where the variants' seen-average order on the first split (first judge) differs from the
    paper's: each such pair, with the field errors and oracle ceilings that explain it. None
    before any judge has run (a synthesis-only pass: backends empty)."""
    if not t["splits"] or not t["backends"]:
        return []
    s, b = t["splits"][0], t["backends"][0]
    ours, paper = {}, {}
    for name, v in t["variants"].items():
        c = v["summary"].get(f"{s}|{b}|nominal", {}).get("seen_avg")
        if c and s in v["paper"]:
            ours[name], paper[name] = c["mean"], v["paper"][s][0]
    notes = []
    names = list(ours)
    for i, a in enumerate(names):
        for c in names[i + 1:]:
            if (ours[a] - ours[c]) * (paper[a] - paper[c]) < 0:
                hi, lo = (a, c) if ours[a] > ours[c] else (c, a)
                notes.append(f"{s} seen avg ({b}): {hi} {ours[hi]:.1f} above {lo} {ours[lo]:.1f}, the paper has "
                             f"{hi} {paper[hi]:.2f} below {lo} {paper[lo]:.2f}. " + " ".join(
                                 _diagnosis(n, t["variants"][n]) for n in (hi, lo)))
    return notes


def _diagnosis(name: str, v: dict) -> str:
    fv, o = v["train"]["final_val"], v["oracle"]
    parts = [f"val contact err {fv['contact_err']:.3g} ({v['fields']})" if fv else "no val curve"]
    parts.append(f"oracle {o['success']:.1f}%" if o and o.get("success") is not None else "no oracle run")
    return f"[{name}: " + ", ".join(parts) + "]"


def markdown(t: dict) -> str:
    columns, rows = table_rows(t)
    lines = ["| " + " | ".join(columns) + " |", "|" + " --- |" * len(columns)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    notes = ordering_notes(t)
    if notes:
        lines += ["", "Order differs from the paper's:"] + [f"- {n}" for n in notes]
    return "\n".join(lines)


def plot_curves(t: dict, path: str | Path) -> Path:
    """Validation L_reg (posterior z solid, prior z dashed) against epochs, one panel per field
    kind (their units differ). Writes a PNG and returns its path."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    kinds = sorted({v["fields"] for v in t["variants"].values()}) or ["mahalanobis"]
    fig, axes = plt.subplots(1, len(kinds), figsize=(6 * len(kinds), 4.2), squeeze=False)
    for ax, kind in zip(axes[0], kinds):
        for name, v in t["variants"].items():
            c = v["train"]["curve"]
            if v["fields"] != kind or not c:
                continue
            x = [p["epoch"] if p["epoch"] is not None else p["step"] for p in c]
            line, = ax.plot(x, [p["l_reg"] for p in c], marker="o", ms=3, label=name)
            ax.plot(x, [p["l_reg_prior"] for p in c], ls="--", marker="x", ms=3, color=line.get_color())
        ax.set_xlabel("epoch")
        ax.set_ylabel(f"val L_reg ({kind} field; dashed: prior z)")
        ax.set_title(f"{kind} fields")
        ax.grid(alpha=0.3)
        if ax.lines:
            ax.legend(fontsize=8)
    fig.tight_layout()
    return figures.save_figure(fig, path)
