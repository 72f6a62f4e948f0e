"""One CLI for every stage: ``python -m mango_jax <stage> [args]`` (or the ``mango`` script)."""
from __future__ import annotations

import importlib
import sys

# stage -> module with a ``main(argv) -> int``; imported lazily so each stage starts fast.
STAGES = {
    "assets": "mango_jax.assets",
    "hands": "mango_jax.hands",
    "objects": "mango_jax.objects",
    "gaussians": "mango_jax.gaussians.cli",
    "sim": "mango_jax.sim",
    "pretrain": "mango_jax.pretrain",
    "data": "mango_jax.graspdata",
    "train": "mango_jax.train.field",
    "eval": "mango_jax.eval.table1",
    "demo": "mango_jax.demo",
}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in STAGES:
        if argv and argv[0] not in ("-h", "--help"):
            print(f"unknown stage {argv[0]!r}", file=sys.stderr)
        print("usage: python -m mango_jax <stage> [args]\nstages: " + ", ".join(STAGES),
              file=sys.stderr)
        return 0 if argv and argv[0] in ("-h", "--help") else 2
    module = importlib.import_module(STAGES[argv[0]])
    return int(module.main(argv[1:]) or 0)


if __name__ == "__main__":
    sys.exit(main())
