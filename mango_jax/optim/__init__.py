"""Optimisation over q: the method's grasp realisation and the optimisation baseline.

- :mod:`.realise`: grasp realisation from a target field (paper Sec. III-F; the one-grasp
  function is ``mango_jax.optim.realise.realise``, not re-exported, so the module stays
  importable under its own name); the batch entry point and the losses are re-exported here;
- :mod:`.synth`: the optimisation baseline, hand-agnostic DexGraspNet-style annealed energy
  minimisation, which also makes the training grasp set (:mod:`mango_jax.dataset`).
"""
from .realise import (RealiseConfig, best_of, guide_loss, loss_terms, pair_distances, pen_loss,
                      realise_batch, self_loss)

__all__ = ["RealiseConfig", "best_of", "guide_loss", "loss_terms", "pair_distances", "pen_loss",
           "realise_batch", "self_loss"]
