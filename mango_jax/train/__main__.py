import sys

from mango_jax.train.field import main

sys.exit(main())
