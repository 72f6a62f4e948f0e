"""``python -m mango_jax.gaussians`` entry point (see mango_jax.gaussians.cli)."""
import sys

from mango_jax.gaussians.cli import main

if __name__ == "__main__":
    sys.exit(main())
