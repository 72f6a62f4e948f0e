"""Networks of the method: the interaction-field model (the robot encoder is ``mango_jax.robot_encoder``)."""
from mango_jax.nets.field_net import FieldNet, FieldNetConfig

__all__ = ["FieldNet", "FieldNetConfig"]
