"""Networks of the method (Flax linen, pure ``apply`` functions).

- :mod:`.robot_encoder`: the morpho-kinematic robot encoder E_robot, its FK decoder and losses;
- :mod:`.field_net`: the interaction-field model (CVAE over keypoint descriptors and primitives).
"""
from mango_jax.nets.field_net import FieldNet, FieldNetConfig

__all__ = ["FieldNet", "FieldNetConfig"]
