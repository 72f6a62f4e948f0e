"""``mango grasp``: any hand (URDF) and any object (mesh) to judged grasps one can look at.

:mod:`.pipeline` resolves and caches the inputs (the hand converted, the object's Gaussians fitted,
both keyed by content hash), synthesises with the released field model, runs the simulation test
and writes the outputs; :mod:`.cli` is ``python -m mango_jax grasp``.
"""
from mango_jax.grasp.pipeline import GraspError, cache_root, resolve_hand, resolve_object, run

__all__ = ["GraspError", "cache_root", "resolve_hand", "resolve_object", "run"]
