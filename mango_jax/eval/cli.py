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
    p.add_argument("--baseline", default=None,
                   help="optimisation-baseline cache (python -m mango_jax data baseline) for its row")
    p.add_argument("--record", default=None,
                   help="also write the table as a JSON record (for `make results`) to this file")
    p.add_argument("--device", default="unknown", help="the machine that ran it, for the record")
    p.add_argument("--command", default=None, help="the command that made the results, for the record")
    p.add_argument("--no-progress", action="store_true")
    args, rest = p.parse_known_args(argv)
    try:
        cfg = config_lib.apply_overrides(T.EvalConfig(), config_lib.parse_cli_overrides(rest))
        T.validate(cfg)
        ensure_writable(args.out, "--out folder")
        if args.markdown:
            ensure_writable(args.markdown, "--markdown file", is_dir=False)
        if cmd == "run":
            print(json.dumps(T.run(cfg, args.out, progress=not args.no_progress)))
        res = T.table(args.out, cfg if cmd == "run" else None)
        saved = cfg if cmd == "run" else config_lib.config_from_dict(
            json.loads((Path(args.out) / "config.json").read_text()), T.EvalConfig)
        base = None if args.baseline is None else baseline_table(
            Path(args.baseline), hand_names=assets.split_hands("seen"), splits=saved.splits)
        md = T.markdown(res, saved, base)
        print(md)
        atomic_write(Path(args.out) / "table1.json",
                     json.dumps({"|".join(k): v for k, v in res.items()}, indent=1) + "\n")
        if args.markdown:
            atomic_write(Path(args.markdown), md + "\n")
        if args.record:
            columns, rows = T.table_rows(res, saved, base)
            records.write_record(args.record, command=args.command or "python -m mango_jax eval " + " ".join(
                sys.argv[1:] if argv is None else [cmd, *argv]), device=args.device, columns=columns, rows=rows,
                config=config_lib.config_to_dict(saved), numbers={"|".join(k): v for k, v in res.items()})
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
