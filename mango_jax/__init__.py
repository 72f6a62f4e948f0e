"""mango-jax: cross-embodiment dexterous grasp synthesis (MANGO-Grasp) in JAX/MJX.

The public API (imported on first use, so ``import mango_jax`` stays cheap)::

    hand = mango_jax.load_hand("allegro")             # a converted hand (name or folder)
    hm = mango_jax.hand_model(hand)                    # its device pytree (HandModel)
    obj = mango_jax.load_object("ycb+banana")          # a mesh (benchmark name or path)
    prims = mango_jax.load_primitives("ycb+banana")    # its G Gaussians as a PrimitiveSet
    p = mango_jax.keypoints(hm, q)                     # P_e(q): q [..., Q] -> [..., N, 3]
    m = mango_jax.field(p, prims)                      # Mahalanobis field [N, G]
    q0 = mango_jax.initial_q(key, hm, prims)           # pre-grasp [Q]
    fm = mango_jax.load_field_model()                  # the released field model
    m_hat = mango_jax.predict_field(fm, hm, prims, q0, z)   # predicted field [N, G]
    q, m_hat = mango_jax.synthesize(fm, hm, prims, key, 64)  # grasps [64, Q] (jittable)
    res = mango_jax.simulate(hand, obj, q)             # the grasp simulation test
    prims = mango_jax.fit_gaussians(mango_jax.gaussians.load_mesh(path), cfg)  # fit primitives

The package is one subpackage per stage, in data-flow order: ``assets`` (inputs, package data),
``hands`` (URDF -> MJCF, FK, HandModel), ``objects`` (meshes, convex hulls), ``gaussians``
(object primitives), ``sim`` (the simulation test), ``optim`` (realisation, the optimisation
baseline ``synth``), ``dataset`` (grasp set, training samples), ``nets``, ``train``, ``eval``.
They are reachable as attributes, as are the former top-level modules under their old names
(``kinematics``, ``handmodel``, ``robot_encoder``, ``pretrain``, ``synth``, ``graspdata``), which
point to their new homes.
"""
import importlib
import os

__version__ = "0.1.0"

# XLA's CPU runtime can wedge in its multi-threaded Eigen pool on long vmapped programs (an upstream
# report; here MJX rollouts hung three times on the CPU, at least the last one by jaxlib 0.10's
# LAPACK kernels, which sim.mjx_batch keeps from splitting: experiments/results/cpu_hang.md).
# Single-threaded Eigen cost about 2% on this project's CPU work and gave identical results. The
# flag touches only the CPU backend and takes effect only if JAX has not started its backend yet.
# Opt out: MANGO_JAX_EIGEN_THREADS=1, or set --xla_cpu_multi_thread_eigen in XLA_FLAGS yourself.
EIGEN_FLAG = "--xla_cpu_multi_thread_eigen=false"


def _xla_flags(env) -> str | None:
    """XLA_FLAGS with :data:`EIGEN_FLAG` added, or None where it is to be left as it is."""
    flags = env.get("XLA_FLAGS", "")
    if env.get("MANGO_JAX_EIGEN_THREADS") == "1" or "--xla_cpu_multi_thread_eigen" in flags:
        return None
    return f"{flags} {EIGEN_FLAG}".strip()


if (_flags := _xla_flags(os.environ)) is not None:
    os.environ["XLA_FLAGS"] = _flags

# attribute -> module (relative to the package): the stages, and old module names -> new homes
_MODULES = {name: name for name in ("assets", "hands", "objects", "gaussians", "sim", "optim",
                                    "dataset", "nets", "train", "eval", "fields", "config", "api")}
_MODULES.update(kinematics="hands.kinematics", handmodel="hands.handmodel",
                robot_encoder="nets.robot_encoder", pretrain="train.pretrain", synth="optim.synth",
                graspdata="dataset")
# public name -> (module, attribute)
_API = {
    "load_hand": ("hands", "load_hand"),
    "hand_model": ("hands.handmodel", "hand_model"),
    "HandModel": ("hands.handmodel", "HandModel"),
    "load_object": ("objects", "load_object"),
    "load_primitives": ("api", "load_primitives"),
    "PrimitiveSet": ("fields", "PrimitiveSet"),
    "keypoints": ("api", "keypoints"),
    "field": ("fields", "field"),
    "initial_q": ("hands.handmodel", "initial_q"),
    "fit_gaussians": ("gaussians", "fit_mesh"),
    "simulate": ("sim", "evaluate"),
    "make_scene": ("sim", "make_scene"),
    "baseline_synthesize": ("optim.synth", "synthesize"),
    "load_field_model": ("train.field", "load_release"),
    "predict_field": ("train.field", "predict_field"),
    "synthesize": ("api", "synthesize"),
}
__all__ = sorted(_API)


def __getattr__(name):
    if name in _API:
        mod, attr = _API[name]
        return getattr(importlib.import_module(f"{__name__}.{mod}"), attr)
    if name in _MODULES:
        return importlib.import_module(f"{__name__}.{_MODULES[name]}")
    raise AttributeError(f"module 'mango_jax' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_API) | set(_MODULES))
