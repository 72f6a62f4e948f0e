"""CLI: ``python -m mango_jax hands convert URDF [--out DIR]`` or ``hands all [--out DIR]``."""
from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from mango_jax import assets
from mango_jax.assets.fileio import OutputPathError, ensure_writable
from mango_jax.hands.mjcf import convert, convert_all
from mango_jax.hands.urdf import HandError

DEFAULT_OUT = assets.DEFAULT_OUT / "hands_mjcf"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m mango_jax hands",
                                description="Convert hand URDFs into <out>/<hand>/ (hand.xml, "
                                            "hand.json, keypoints.npz)")
    sub = p.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("convert", help="convert one URDF (path) into OUT")
    a.add_argument("urdf")
    a.add_argument("--out", default=None,
                   help=f"the converted hand's folder (default {DEFAULT_OUT}/<URDF file stem>)")
    b = sub.add_parser("all", help="convert every hand under the asset root into OUT/<hand>/")
    b.add_argument("--out", default=str(DEFAULT_OUT),
                   help=f"hands folder (default {DEFAULT_OUT}; the committed one is hands_mjcf)")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        if args.cmd == "convert":
            out = Path(args.out) if args.out else DEFAULT_OUT / Path(args.urdf).stem
            print(convert(args.urdf, ensure_writable(out, "converted hand folder")))
        else:
            convert_all(ensure_writable(Path(args.out), "hands folder"))
    except (HandError, assets.AssetError, OutputPathError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0
