"""Geometry-oriented 3D Gaussian primitives of objects (paper Sec. III-C).

Host-side building (:mod:`.mesh`, :mod:`.raycast`: repaired meshes, ray-cast targets), jitted
stages (:mod:`.raster`, :mod:`.losses`, :mod:`.fit`), the ablation variants (:mod:`.variants`),
files (:mod:`.io`), metrics (:mod:`.quality`), configs (:mod:`.config`) and the CLI
(:mod:`.cli`, ``python -m mango_jax gaussians``). Typical use::

    from mango_jax import gaussians
    prims, info = gaussians.load_npz(gaussians.COMMITTED / "ycb+banana.npz")
    prims = gaussians.fit_mesh(gaussians.load_mesh("my_mesh.ply"), gaussians.default_config())
"""
from mango_jax.gaussians.config import FitConfig, cpu_config, default_config, override
from mango_jax.gaussians.fit import (Primitives, Scene, densify_stage, fit_mesh, fit_meshes, prepare_scene,
                                     refine_stage)
from mango_jax.gaussians.io import COMMITTED, load_npz, read_ply, save_npz, save_ply
from mango_jax.gaussians.mesh import MeshError, load_mesh
from mango_jax.gaussians.raster import render, render_dense
from mango_jax.gaussians.variants import mesh_fitted, point_cloud

__all__ = ["COMMITTED", "FitConfig", "MeshError", "Primitives", "Scene", "cpu_config", "default_config",
           "densify_stage", "fit_mesh", "fit_meshes", "load_mesh", "load_npz", "mesh_fitted", "override",
           "point_cloud", "prepare_scene", "read_ply", "refine_stage", "render", "render_dense",
           "save_npz", "save_ply"]
