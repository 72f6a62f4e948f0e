"""mango-jax: cross-embodiment dexterous grasp synthesis (MANGO-Grasp) in JAX/MJX.

Public modules, one per stage (imported on first use so ``import mango_jax`` stays cheap):

* ``assets``      where hand URDFs and object meshes live; ``make assets`` downloads them
* ``hands``       URDF -> MJCF conversion, keypoints, ``load_hand``
* ``kinematics``  MJX forward kinematics and keypoints P_e(q) (jit/vmap)
* ``objects``     object meshes: repair, samples, mass, convex decomposition
* ``gaussians``   geometry-oriented 3D Gaussian primitives
* ``sim``         the grasp simulation test (batched MJX, MuJoCo C reference)
* ``robot_encoder`` / ``pretrain``  morpho-kinematic keypoint descriptors
* ``synth`` / ``graspdata``  optimisation-based grasp synthesis and the training grasp set
"""
import importlib

__version__ = "0.1.0"
__all__ = ["assets", "hands", "kinematics", "objects", "gaussians", "sim", "robot_encoder",
           "pretrain", "synth", "graspdata"]


def __getattr__(name):
    if name in __all__:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module 'mango_jax' has no attribute {name!r}")
