"""Training of the two networks: loss, jitted step, resumable loop, release file.

- :mod:`.pretrain`: the morpho-kinematic robot encoder (paper Sec. III-D) on configuration
  pairs of the seen hands (:mod:`mango_jax.dataset.pairs`);
- :mod:`.field`: the interaction-field model (paper Sec. III-E) on the committed grasp set
  (:mod:`mango_jax.dataset.field_data`), data-parallel over the local devices;
- :mod:`.runs`: run directories (orbax checkpoints, resumability, damaged-checkpoint fallback);
- :mod:`.cli`: ``python -m mango_jax pretrain ...`` and ``python -m mango_jax train ...``.
"""
