"""One CLI for every stage: ``python -m mango_jax <stage> [args]`` (or the ``mango`` script)."""
from __future__ import annotations

import importlib
import sys

# stage -> "module:function" with ``function(argv) -> int``; imported lazily so each stage starts fast.
STAGES = {
    "assets": "mango_jax.assets.cli:main",
    "hands": "mango_jax.hands.cli:main",
    "objects": "mango_jax.objects.cli:main",
    "gaussians": "mango_jax.gaussians.cli:main",
    "sim": "mango_jax.sim.cli:main",
    "pretrain": "mango_jax.train.cli:pretrain_main",
    "data": "mango_jax.dataset.cli:main",
    "train": "mango_jax.train.cli:field_main",
    "eval": "mango_jax.eval.cli:main",
    "results": "mango_jax.eval.cli:results_main",
    "ablations": "mango_jax.eval.cli:ablations_main",
    "demo": "mango_jax.demo:main",
    "grasp": "mango_jax.grasp.cli:main",
}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in STAGES:
        if argv and argv[0] not in ("-h", "--help"):
            print(f"unknown stage {argv[0]!r}", file=sys.stderr)
        print("usage: python -m mango_jax <stage> [args]\nstages: " + ", ".join(STAGES),
              file=sys.stderr)
        return 0 if argv and argv[0] in ("-h", "--help") else 2
    module, _, function = STAGES[argv[0]].partition(":")
    return int(getattr(importlib.import_module(module), function)(argv[1:]) or 0)


if __name__ == "__main__":
    sys.exit(main())
