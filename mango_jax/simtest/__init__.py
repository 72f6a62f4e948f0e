"""Parts of the simulation test (:mod:`mango_jax.sim`, the public entry point) kept apart:

- :mod:`.mjx_batch`: the MJX path, one compiled rollout per hand with the object as data;
- :mod:`.render`: image strips of a rollout.
"""
