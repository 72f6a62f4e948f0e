"""CLI: ``python -m mango_jax assets download [--out DIR] [--only PATTERN] [--base-url URL]``."""
from __future__ import annotations

import argparse
import sys

from mango_jax.assets.fileio import OutputPathError, ensure_writable
from mango_jax.assets.manifest import UPSTREAM_BASE, download
from mango_jax.assets.resolve import AssetError


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m mango_jax assets")
    sub = p.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("download", help="download + convert the manifest's assets (resumable)")
    d.add_argument("--out", default="assets",
                   help="asset root to write (default ./assets, the first one the library searches)")
    d.add_argument("--only", default=None, help="fnmatch pattern on paths, e.g. 'objects/ycb/*'")
    d.add_argument("--base-url", default=None, help=f"mirror replacing {UPSTREAM_BASE}")
    args = p.parse_args(argv)
    try:
        ensure_writable(args.out, "asset root")
        recs = download(args.out, only=args.only, base_url=args.base_url)
    except (AssetError, OutputPathError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    written = [r for r in recs if r["status"] == "written"]
    differ = [r["path"] for r in written if not r.get("matches_shared", True)]
    print(f"{len(recs)} files in {args.out}: {len(written)} written, {len(recs) - len(written)} kept"
          + (f"; {len(differ)} decimated meshes differ byte-wise from the shared copies "
             "(library versions), face bounds checked" if differ else ""))
    return 0
