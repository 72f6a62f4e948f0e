"""Image strips of a simulation-test rollout (:func:`mango_jax.sim.render_strip`).

MuJoCo's offscreen renderer when GL works, else the collision geoms drawn with matplotlib.
"""
from __future__ import annotations

import os

import mujoco
import numpy as np


def render_strip(scene, traj: np.ndarray, path: str | os.PathLike, n_frames: int = 8,
                 size: int = 320) -> str:
    """Save a strip of n_frames images of a trajectory [T, nq] to path (PNG). Uses MuJoCo's
    offscreen renderer when GL works, else draws the collision geoms with matplotlib.
    Returns the renderer used ('mujoco' or 'matplotlib')."""
    idx = np.linspace(0, len(traj) - 1, n_frames).astype(int)
    m = scene.mj_model
    d = mujoco.MjData(m)
    frames, used = [], "mujoco"
    try:
        r = mujoco.Renderer(m, size, size)
        opt = mujoco.MjvOption()
        opt.geomgroup[:] = [1, 1, 1, 1, 0, 0]
        cam = mujoco.MjvCamera()
        mujoco.mjv_defaultFreeCamera(m, cam)
        cam.lookat[:] = traj[0, -7:-4]
        cam.distance = 0.5
        for i in idx:
            d.qpos[:] = traj[i]
            mujoco.mj_forward(m, d)
            r.update_scene(d, cam, opt)
            frames.append(r.render().copy())
        r.close()
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, axes = plt.subplots(1, n_frames, figsize=(2.5 * n_frames, 2.8))
        for ax, f, i in zip(np.atleast_1d(axes), frames, idx):
            ax.imshow(f)
            ax.set_title(f"t={(i + 1) * scene.cfg.timestep:.2f}s", fontsize=8)
            ax.axis("off")
    except Exception:  # no GL context on this machine: draw the geoms from their poses
        used = "matplotlib"
        fig = _matplotlib_strip(scene, traj, idx)
    fig.savefig(path, dpi=90, bbox_inches="tight")
    import matplotlib.pyplot as plt
    plt.close(fig)
    return used


def _matplotlib_strip(scene, traj, idx):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import trimesh

    m = scene.mj_model
    d = mujoco.MjData(m)
    shapes = {}
    for g in range(m.ngeom):
        t, s = m.geom_type[g], m.geom_size[g]
        if not (m.geom_contype[g] or m.geom_conaffinity[g]):
            continue
        if t == mujoco.mjtGeom.mjGEOM_MESH:
            a, n = m.mesh_vertadr[m.geom_dataid[g]], m.mesh_vertnum[m.geom_dataid[g]]
            v = m.mesh_vert[a:a + n]
            shapes[g] = trimesh.convex.convex_hull(v)
        elif t == mujoco.mjtGeom.mjGEOM_BOX:
            shapes[g] = trimesh.creation.box(extents=2 * s)
        elif t == mujoco.mjtGeom.mjGEOM_CAPSULE:
            shapes[g] = trimesh.creation.capsule(height=2 * s[1], radius=s[0], count=[8, 8])
        elif t == mujoco.mjtGeom.mjGEOM_SPHERE:
            shapes[g] = trimesh.creation.icosphere(1, radius=s[0])
    fig = plt.figure(figsize=(2.6 * len(idx), 2.8))
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection
    center = traj[0, -7:-4] + 0.0
    for k, i in enumerate(idx):
        ax = fig.add_subplot(1, len(idx), k + 1, projection="3d")
        d.qpos[:] = traj[i]
        mujoco.mj_kinematics(m, d)
        for g, mesh in shapes.items():
            v = mesh.vertices @ d.geom_xmat[g].reshape(3, 3).T + d.geom_xpos[g]
            obj = m.geom_bodyid[g] == scene.obj_body
            ax.add_collection3d(Poly3DCollection(v[mesh.faces], alpha=0.5 if obj else 0.35,
                                                 facecolor="tab:orange" if obj else "tab:blue",
                                                 edgecolor="none"))
        c = center
        ax.set_xlim(c[0] - .15, c[0] + .15)
        ax.set_ylim(c[1] - .15, c[1] + .15)
        ax.set_zlim(c[2] - .15, c[2] + .15)
        ax.set_title(f"t={(i + 1) * scene.cfg.timestep:.2f}s", fontsize=8)
        ax.set_axis_off()
    return fig

