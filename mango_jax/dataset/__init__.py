"""Training data of the two networks and the grasp set they are trained on (host-side building,
jitted batch functions).

- :mod:`.candidates`: synthesised candidate grasps, judged by the simulation test;
- :mod:`.grasps`: the training grasp set (``mango_jax/data/grasps``) from judged candidates;
- :mod:`.priors`: contact priors of the seen hands from their grasps;
- :mod:`.baseline`, :mod:`.report`: the optimisation baseline on the test splits, the report;
- :mod:`.pairs`: configuration pairs for the robot encoder's pretraining;
- :mod:`.field_data`: samples of the interaction-field model (hold-out, pre-grasp q0, batches);
- :mod:`.robust`: robust labels (every grasp under the simulation variants), merged into the set;
- :mod:`.cli`: ``python -m mango_jax data {data,priors,baseline,report,robust-judge,robust}``.
"""
from mango_jax.dataset.baseline import BaselineConfig, baseline_summary, baseline_table, run_baseline
from mango_jax.dataset.candidates import (candidate_path, is_judged, judge_file, object_geometry,
                                          sim_signature, stable_seed, synth_objects)
from mango_jax.dataset.field_data import (FieldBatch, FieldDataConfig, HandGrasps, data_hash,
                                          load_hand_grasps, load_primitives, make_batch,
                                          primitives_path)
from mango_jax.dataset.grasps import (DEFAULT_ROOT, GRASPS_DIR, TEST_SPLITS, TRAIN_SPLIT, DataConfig,
                                      finalize_pair, joint_diversity, load_grasps, make_data,
                                      near_duplicate_keep, pair_path, rounds_ahead, seen_hands,
                                      target)
from mango_jax.dataset.priors import PriorConfig, contact_prior, hand_surface_points, make_priors
from mango_jax.dataset.report import write_report

__all__ = ["BaselineConfig", "DEFAULT_ROOT", "DataConfig", "FieldBatch", "FieldDataConfig", "GRASPS_DIR",
           "HandGrasps", "PriorConfig", "TEST_SPLITS", "TRAIN_SPLIT", "baseline_summary",
           "baseline_table", "candidate_path", "contact_prior", "data_hash", "finalize_pair",
           "hand_surface_points", "is_judged", "joint_diversity", "judge_file", "load_grasps",
           "load_hand_grasps", "load_primitives", "make_batch", "make_data", "make_priors",
           "near_duplicate_keep", "object_geometry", "pair_path", "primitives_path", "rounds_ahead", "target",
           "run_baseline", "seen_hands", "sim_signature", "stable_seed", "synth_objects",
           "write_report"]
