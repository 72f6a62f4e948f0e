"""Hands: URDF -> MJCF conversion, loading, forward kinematics, and the device-side HandModel.

- :mod:`.urdf`, :mod:`.collision`: a URDF read into a kinematic tree; one collision primitive per
  link (host side);
- :mod:`.mjcf`: the conversion into ``<hands root>/<hand>/`` (hand.xml, hand.json, keypoints.npz);
- :mod:`.load`: converted hands by name or folder (:class:`Hand`, host side);
- :mod:`.kinematics`: MJX forward kinematics and keypoints P_e(q) (jittable);
- :mod:`.handmodel`: :class:`~mango_jax.hands.handmodel.HandModel`, one hand's device pytree, and
  the functions over it (keypoints, pre-grasp q0, feasible-set projection);
- :mod:`.cli`: ``python -m mango_jax hands``.
"""
from mango_jax.hands.load import (DEFAULT_HANDS, HANDS_ENV, Hand, check_q, contact_prior, hands_root,
                                  list_hands, load_hand, load_spec, urdf_dir)
from mango_jax.hands.mjcf import (COLLISION_GROUP, FORMAT_VERSION, HAND_CONAFFINITY, HAND_CONTYPE,
                                  VISUAL_GROUP, WRIST_JOINTS, ConvertConfig, body_graph,
                                  canonical_qpos, convert, convert_all, farthest_point_sampling,
                                  keypoint_bodies)
from mango_jax.hands.urdf import HandError

__all__ = ["COLLISION_GROUP", "ConvertConfig", "DEFAULT_HANDS", "FORMAT_VERSION", "HANDS_ENV",
           "HAND_CONAFFINITY", "HAND_CONTYPE", "Hand", "HandError", "VISUAL_GROUP", "WRIST_JOINTS",
           "body_graph", "canonical_qpos", "check_q", "contact_prior", "convert", "convert_all",
           "farthest_point_sampling", "hands_root", "keypoint_bodies", "list_hands", "load_hand",
           "load_spec", "urdf_dir"]
