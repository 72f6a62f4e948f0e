"""CLI: ``python -m mango_jax objects decompose [--all | NAME ...] [--out DIR]``."""
from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from mango_jax import assets
from mango_jax.assets.fileio import OutputPathError, ensure_writable
from mango_jax.objects.decompose import cache_dirs, decompose_all


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m mango_jax objects")
    sub = p.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("decompose", help="precompute convex decompositions (cached)")
    d.add_argument("names", nargs="*", help="benchmark names (dataset+name) or mesh paths")
    d.add_argument("--all", action="store_true", help="all benchmark objects")
    d.add_argument("--out", type=Path, default=None,
                   help="output dir (default: the user cache; mango_jax/data/convex to commit)")
    args = p.parse_args(argv)
    names = assets.all_objects() if args.all else args.names
    if not names:
        p.error("name objects or pass --all")
    out = args.out or cache_dirs()[1]
    logging.basicConfig(level=logging.WARNING)
    try:
        ensure_writable(out, "decomposition folder")
        for r in decompose_all(names, out):
            print(json.dumps(r), flush=True)
    except (OutputPathError, ValueError, KeyError, FileNotFoundError) as e:
        print(f"error: {e.args[0] if isinstance(e, KeyError) and e.args else e}", file=sys.stderr)
        return 2
    return 0
