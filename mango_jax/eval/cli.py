"""CLIs of the evaluation stage: ``python -m mango_jax eval {run,table}`` (Table I, :mod:`.table1`)
and ``python -m mango_jax results`` (RESULTS.md from the committed records, :mod:`.records`)."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from mango_jax import assets
from mango_jax import config as config_lib
from mango_jax.assets.fileio import atomic_write, ensure_writable
from mango_jax.dataset.baseline import baseline_table
from mango_jax.eval import records
from mango_jax.eval import table1 as T


def main(argv: list[str] | None = None) -> int:
    """``python -m mango_jax eval {run,table}``: Table I of the released field model."""
    argv = list(sys.argv[1:] if argv is None else argv)
    cmd = argv.pop(0) if argv and argv[0] in ("run", "table") else "run"
    p = argparse.ArgumentParser(prog=f"python -m mango_jax eval {cmd}",
                                description="Table I: synthesise and judge on the test splits. "
                                            "Config overrides: --config.KEY=VALUE.")
    p.add_argument("--out", default="runs/eval")
    p.add_argument("--markdown", default=None, help="also write the table to this file")
    p.add_argument("--figure", default=None, help="also draw the table as bars into this PNG")
    p.add_argument("--baseline", default=None,
                   help="optimisation-baseline cache (python -m mango_jax data baseline) for its row")
    p.add_argument("--record", default=None,
                   help="also write the table as a JSON record (for `make results`) to this file")
    p.add_argument("--device", default="unknown", help="the machine that ran it, for the record")
    p.add_argument("--command", default=None, help="the command that made the results, for the record")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--shard", default="0/1", help="run: only shard I of N of the jobs (one process "
                   "per GPU or host, same --out); then `eval table` once all have finished")
    args, rest = p.parse_known_args(argv)
    try:
        cfg = config_lib.apply_overrides(T.EvalConfig(), config_lib.parse_cli_overrides(rest))
        T.validate(cfg)
        i, sep, n = args.shard.partition("/")
        if not (sep and i.isdigit() and n.isdigit()):
            raise ValueError(f"--shard {args.shard!r}: write I/N, e.g. --shard 0/2")
        shard = (int(i), int(n))
        T.shard_jobs([], shard)                      # checks 0 <= I < N before any work
        ensure_writable(args.out, "--out folder")
        for path, what in ((args.markdown, "--markdown file"), (args.figure, "--figure file")):
            if path:
                ensure_writable(path, what, is_dir=False)
        if cmd == "run":
            print(json.dumps(T.run(cfg, args.out, progress=not args.no_progress, shard=shard)))
            if shard[1] > 1:          # the other shards' files may not exist yet
                print(f"shard {shard[0]}/{shard[1]} done; tabulate with `python -m mango_jax eval "
                      f"table --out {args.out}` once every shard has finished")
                return 0
        # `table` tabulates with the folder's config; --config.KEY=VALUE narrows it (e.g. seeds=0)
        saved = cfg if cmd == "run" else config_lib.apply_overrides(config_lib.config_from_dict(
            json.loads((Path(args.out) / "config.json").read_text()), T.EvalConfig),
            config_lib.parse_cli_overrides(rest))
        if cmd == "table":            # `run` validated its config above
            T.validate(saved)
        res = T.table(args.out, saved)
        base = None if args.baseline is None else baseline_table(
            Path(args.baseline), hand_names=assets.split_hands("seen"), splits=saved.splits)
        agree = T.judge_agreement(args.out, saved)
        md = T.markdown(res, saved, base, agree)
        print(md)
        numbers = {"|".join(k): v for k, v in res.items()} | {
            f"{h}|{s}|mjx-vs-c": v for (h, s), v in agree.items()}
        atomic_write(Path(args.out) / "table1.json", json.dumps(numbers, indent=1) + "\n")
        if args.markdown:
            atomic_write(Path(args.markdown), md + "\n")
        if args.figure:
            T.plot(res, saved, args.figure, base)
        if args.record:
            columns, rows = T.table_rows(res, saved, base)
            records.write_record(args.record, command=args.command or "python -m mango_jax eval " + " ".join(
                sys.argv[1:] if argv is None else [cmd, *argv]), device=args.device, columns=columns, rows=rows,
                config=config_lib.config_to_dict(saved), numbers=numbers)
    except (ValueError, FileNotFoundError, KeyError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


def results_main(argv: list[str] | None = None) -> int:
    """``python -m mango_jax results``: RESULTS.md's record blocks from the JSON records."""
    p = argparse.ArgumentParser(prog="python -m mango_jax results",
                                description="Regenerate RESULTS.md's record blocks from JSON records")
    p.add_argument("--results", required=True, help="markdown file whose record blocks are rewritten")
    p.add_argument("--records", required=True, help="folder of the JSON records")
    a = p.parse_args(argv)
    try:
        print("regenerated:", ", ".join(records.regenerate(a.results, a.records)) or "none")
    except (ValueError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


def ablations_main(argv: list[str] | None = None) -> int:
    """``python -m mango_jax ablations {run,table,list}``: Table II (:mod:`.table2`)."""
    import time
    from mango_jax.eval import ablations as A
    from mango_jax.eval import table2 as T2
    from mango_jax.train import field as field_train

    argv = list(sys.argv[1:] if argv is None else argv)
    command = "python -m mango_jax ablations " + " ".join(argv)
    cmd = argv.pop(0) if argv and argv[0] in ("run", "table", "list") else "run"
    p = argparse.ArgumentParser(prog=f"python -m mango_jax ablations {cmd}",
                                description="Table II: train and evaluate the ablation variants like the "
                                            "full model. Config overrides: --config.train.KEY=V, "
                                            "--config.eval.KEY=V (saved in OUT/config.json on the first run).")
    p.add_argument("--out", default="runs/ablations")
    p.add_argument("--variants", default="", help=f"comma-separated (default all): {', '.join(A.VARIANTS)}")
    p.add_argument("--schedule-from", default=str(field_train.RELEASE),
                   help="a new OUT's shared training config is this release's (default: the package's, "
                        "Table I's model); 'none' = the trainer's defaults")
    p.add_argument("--deadline-s", type=float, default=0.0,
                   help="run: start no training or evaluation after this many seconds (0 = none)")
    p.add_argument("--phase", choices=T2.PHASES, default="all",
                   help="run: all (train then evaluate each variant), train (releases only), eval")
    p.add_argument("--reserve-s", type=float, default=60.0,
                   help="run: seconds kept before the deadline for the release export")
    p.add_argument("--markdown", default=None, help="also write the table to this file")
    p.add_argument("--record", default=None, help="also write the table as a JSON record (make results)")
    p.add_argument("--figure", default=None, help="write the validation curves to this PNG instead of OUT/curves.png")
    p.add_argument("--device", default=None, help="the machine, for the record (default: the training devices)")
    p.add_argument("--no-progress", action="store_true")
    args, rest = p.parse_known_args(argv)
    try:
        if cmd == "list":
            for v in A.VARIANTS.values():
                print(f"{v.name:10s} {v.description}\n{'':10s} train {A.train_overrides(v)} realise "
                      f"{dict(v.realise)} paper {v.paper or '-'}")
            return 0
        overrides = config_lib.parse_cli_overrides(rest)
        out = Path(args.out)
        for path, what in ((args.markdown, "--markdown file"), (args.record, "--record file"),
                           (args.figure, "--figure file")):
            if path:
                ensure_writable(path, what, is_dir=False)
        if cmd == "run":
            ensure_writable(out, "--out folder")
            sched = None if args.schedule_from.lower() == "none" else args.schedule_from
            cfg = T2.resolve_config(out, overrides, sched)
            deadline = time.monotonic() + args.deadline_s if args.deadline_s > 0 else None
            print(json.dumps(T2.run(cfg, out, args.variants or None, deadline=deadline,
                                    progress=not args.no_progress, reserve_s=args.reserve_s,
                                    phase=args.phase)), flush=True)
        elif overrides:
            raise ValueError("table takes no --config overrides (it reads OUT/config.json)")
        if not (out / "config.json").is_file():
            raise FileNotFoundError(f"{out / 'config.json'} not found; run `python -m mango_jax ablations run "
                                    f"--out {out}` first")
        t = T2.table(out)
        md = T2.markdown(t)
        print(md)
        atomic_write(out / "table2.md", md + "\n")
        atomic_write(out / "table2.json", json.dumps(t, indent=1) + "\n")
        T2.plot_curves(t, args.figure or out / "curves.png")   # one picture, where it is asked for
        if args.markdown:
            atomic_write(Path(args.markdown), md + "\n")
        if args.record:
            columns, rows = T2.table_rows(t)
            devices = sorted({d for v in t["variants"].values() for d in v["train"]["devices"]})
            records.write_record(args.record, command=command, device=args.device or ", ".join(devices) or "unknown",
                                 columns=columns, rows=rows,
                                 config=json.loads((out / "config.json").read_text()), numbers=t,
                                 note=" ".join(T2.ordering_notes(t)))
    except (ValueError, FileNotFoundError, KeyError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0
