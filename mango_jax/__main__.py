import sys

from mango_jax.cli import main

sys.exit(main())
