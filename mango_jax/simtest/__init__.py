"""Parts of the simulation test (:mod:`mango_jax.sim`, the public entry point) kept apart:

- :mod:`.mjx_batch`: the MJX path, one compiled rollout per hand with the object as data;
- :mod:`.render`: image strips of a rollout;
- :mod:`.variants`: the fixed robust-success variants (``sim.ROBUST_VARIANTS``);
- :mod:`.hand_hulls`: hand collision as each link's mesh hull (one of the variants).
"""
