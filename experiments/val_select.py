"""Choosing between field-model releases without the test objects: each release's grasps on the
training objects (cmap.train; the held-out validation grasps come from the same objects), seen
hands only, judged by MuJoCo C. Test splits and the zero-shot hand are never read, so a choice
made here is not tuned on what Table I reports.

Make each folder with ``eval run`` (one per release), then tabulate them together:

    python -m mango_jax eval run --out runs/val/<name> --config.release=<release.msgpack> \\
        --config.splits=cmap.train --config.objects_limit=47 --config.n_per_object=12 \\
        --config.seeds=0 --config.hands=shadowhand,allegro,barrett --config.backends=c
    python experiments/val_select.py --run <name>=runs/val/<name> ... --record <record.json>
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from mango_jax import assets
from mango_jax import config as config_lib
from mango_jax.eval import records
from mango_jax.eval import table1 as T


def summarise(folder: str | Path) -> dict:
    """{hand: success %, 'seen_avg': %, 'grasps': per hand, 'objects': n} of one eval folder on
    cmap.train (C judge). Raises ValueError if the folder was run on anything else."""
    folder = Path(folder)
    cfg = config_lib.config_from_dict(json.loads((folder / "config.json").read_text()), T.EvalConfig)
    seen = assets.split_hands("seen")
    if tuple(cfg.splits) != ("cmap.train",) or set(T.eval_hands(cfg)) - set(seen):
        raise ValueError(f"{folder}: run it on --config.splits=cmap.train with seen hands only "
                         f"(it has splits {list(cfg.splits)}, hands {T.eval_hands(cfg)})")
    res = T.table(folder, cfg)
    rows = {h: res[(h, "cmap.train", "c")] for h in T.eval_hands(cfg) if (h, "cmap.train", "c") in res}
    if len(rows) != len(T.eval_hands(cfg)) or any(r["n_objects"] != r["n_expected"] for r in rows.values()):
        raise ValueError(f"{folder}: not every (hand, object) has its C labels yet; finish `eval run` first")
    out = {h: r["mean"] for h, r in rows.items()}
    out["seen_avg"] = float(np.mean(list(out.values())))
    out["grasps"] = cfg.n_per_object * len(cfg.seeds) * next(iter(rows.values()))["n_objects"]
    out["objects"] = next(iter(rows.values()))["n_objects"]
    out["release"] = cfg.release or "(package)"
    return out


def paired(base: str | Path, other: str | Path, hands: list[str], split: str = "cmap.train") -> dict:
    """{hand: (both, base only, other only, neither)}: per-grasp C success of two folders whose
    grasp i of a file is drawn from the same keys (e.g. ``realise.restarts`` 1 and K), over the
    (hand, object, seed) files of ``split`` both have."""
    out = {}
    for h in hands:
        n = np.zeros(4, int)
        for f in sorted((Path(other) / h / split).glob("*.npz")):
            g = Path(base) / h / split / f.name
            if not g.is_file():
                continue
            a, b = np.load(g)["success_c"], np.load(f)["success_c"]
            n += [int(np.sum(a & b)), int(np.sum(a & ~b)), int(np.sum(~a & b)), int(np.sum(~a & ~b))]
        out[h] = tuple(int(x) for x in n)
    return out


def figure(runs: dict, hands: list[str], path: str | Path) -> None:
    """Grouped bars: success per seen hand and the average, one bar per release."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    groups = [*hands, "seen_avg"]
    w = 0.8 / len(runs)
    fig, ax = plt.subplots(figsize=(1.6 + 1.5 * len(groups), 3.8))
    for i, (name, r) in enumerate(runs.items()):
        xs = [g + (i - (len(runs) - 1) / 2) * w for g in range(len(groups))]
        bars = ax.bar(xs, [r[g] for g in groups], w, label=name)
        ax.bar_label(bars, fmt="%.0f", fontsize=6)
    ax.set_xticks(range(len(groups)), [g.replace("_", " ") for g in groups])
    ax.set_ylabel("success on cmap.train (%, C)")
    # above the axes: a legend inside would cover the bars of the busiest group
    ax.legend(fontsize=7, frameon=False, ncol=min(4, len(runs)), loc="lower center", bbox_to_anchor=(0.5, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--run", action="append", required=True, help="NAME=FOLDER (an eval run on cmap.train)")
    p.add_argument("--record", default=None, help="write the table as a JSON record (make results)")
    p.add_argument("--figure", default=None, help="also draw the table as grouped bars (PNG)")
    p.add_argument("--device", default="this CPU", help="the machine, for the record")
    p.add_argument("--command", default=None, help="the commands that made the folders, for the record")
    p.add_argument("--paired", action="store_true",
                   help="also count, per hand, grasps held by the first run only and by each other run only")
    a = p.parse_args(argv)
    try:
        runs = {}
        for spec in a.run:
            name, sep, folder = spec.partition("=")
            if not sep:
                raise ValueError(f"--run {spec!r}: write NAME=FOLDER")
            runs[name] = summarise(folder)
    except (ValueError, FileNotFoundError, KeyError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    hands = [h for h in assets.split_hands("seen") if all(h in r for r in runs.values())]
    columns = ["release", *hands, "seen avg", "grasps per hand", "objects"]
    rows = [[n, *(f"{r[h]:.1f}" for h in hands), f"{r['seen_avg']:.1f}", r["grasps"], r["objects"]]
            for n, r in runs.items()]
    print(records.render(dict(columns=columns, rows=rows, date="", commit="", device="", command="")).split("\n\n")[0])
    pairs = {}
    if a.paired:
        base = a.run[0].partition("=")[2]
        for spec in a.run[1:]:
            name, _, folder = spec.partition("=")
            pairs[name] = paired(base, folder, hands)
            for h, (both, b_only, o_only, neither) in pairs[name].items():
                print(f"{name} against {a.run[0].partition('=')[0]}, {h}: held by both {both}, by the first "
                      f"only {b_only}, by {name} only {o_only}, by neither {neither}")
    if a.figure:
        figure(runs, hands, a.figure)
    if a.record:
        records.write_record(a.record, command=a.command or "python experiments/val_select.py " + " ".join(
            sys.argv[1:] if argv is None else argv), device=a.device, columns=columns, rows=rows,
            numbers={n: r for n, r in runs.items()} | ({"paired": pairs} if pairs else {}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
