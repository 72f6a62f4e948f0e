"""Optimisation stages of the method: grasp realisation from a target field (paper Sec. III-F).

``mango_jax.optim.realise`` is the module (the one-grasp function is
``mango_jax.optim.realise.realise``; it is not re-exported here, so the module stays importable
under its own name). The batch entry point and the losses are re-exported.
"""
from .realise import (RealiseConfig, best_of, guide_loss, loss_terms, pair_distances, pen_loss,
                      realise_batch, self_loss)

__all__ = ["RealiseConfig", "best_of", "guide_loss", "loss_terms", "pair_distances", "pen_loss",
           "realise_batch", "self_loss"]
