"""Geometry-oriented 3D Gaussian primitives (paper Sec. III-C).

Typical use::

    from mango_jax import gaussians
    prims, info = gaussians.load_npz("mango_jax/data/gaussians/ycb+banana.npz")
    prims = gaussians.fit_mesh(gaussians.load_mesh("my_mesh.ply"), gaussians.default_config())
"""
from mango_jax.gaussians.config import FitConfig, cpu_config, default_config, override
from mango_jax.gaussians.fit import (Primitives, Scene, densify_stage, fit_mesh, fit_meshes, prepare_scene,
                                     refine_stage)
from mango_jax.gaussians.io import load_npz, read_ply, save_npz, save_ply
from mango_jax.gaussians.mesh import MeshError, load_mesh
from mango_jax.gaussians.raster import render, render_dense
from mango_jax.gaussians.variants import mesh_fitted, point_cloud

__all__ = ["FitConfig", "MeshError", "Primitives", "Scene", "cpu_config", "default_config", "densify_stage",
           "fit_mesh", "fit_meshes", "load_mesh", "load_npz", "mesh_fitted", "override", "point_cloud",
           "prepare_scene", "read_ply", "refine_stage", "render", "render_dense", "save_npz", "save_ply"]
