"""Grasps of the committed grasp set picked by round and key index (stable across re-keeps, which
change the file's row order)."""
from __future__ import annotations

import numpy as np

from mango_jax import dataset


def round_q(hand: str, obj: str, keys, rnd: int = 0) -> np.ndarray:
    """q [len(keys), Q] float32: the committed grasps of round ``rnd`` with these key indices, in order."""
    with np.load(dataset.GRASPS_DIR / hand / f"{obj}.npz") as z:
        in_round = z["seed"] == dataset.stable_seed(0, hand, obj, rnd)
        rows = [int(np.flatnonzero(in_round & (z["key_index"] == k))[0]) for k in keys]
        return z["q"][rows].astype(np.float32)
