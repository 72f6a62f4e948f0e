"""Training data of the interaction-field model (samples, hold-out, pre-grasp initialisation)."""
from mango_jax.dataset.field_data import (FieldBatch, FieldDataConfig, HandGrasps, data_hash,
                                          load_hand_grasps, load_primitives, make_batch,
                                          primitives_path)

__all__ = ["FieldBatch", "FieldDataConfig", "HandGrasps", "data_hash", "load_hand_grasps",
           "load_primitives", "make_batch", "primitives_path"]
