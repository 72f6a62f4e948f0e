"""Training of the interaction-field model (``python -m mango_jax train``)."""
