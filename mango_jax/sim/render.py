"""Pictures of scenes: a rollout's strip (:func:`render_strip`), a grid of poses (:func:`render_poses`).

MuJoCo's offscreen renderer where GL works (a display, or ``MUJOCO_GL=egl|osmesa``), else the
collision geoms drawn with matplotlib.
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
    titles = [f"t={(i + 1) * scene.cfg.timestep:.2f}s" for i in idx]
    return render_poses(scene, traj[idx], titles, path, size=size)


def render_poses(scene, qpos: np.ndarray, titles: list[str], path: str | os.PathLike,
                 size: int = 320, cols: int = 8) -> str:
    """Save one image per scene pose qpos [K, nq] (hand joints, then the object's free joint) in a
    grid of ``cols`` columns, titled, to path (PNG); the renderer used is returned."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = scene.mj_model
    d = mujoco.MjData(m)
    frames, used = [], "mujoco"
    rows, cols = -(-len(qpos) // cols), min(cols, len(qpos))
    try:
        # A failed GL context creation can abort the process on a second attempt (libc++abi), so
        # MuJoCo's renderer is only tried where a context can exist: a display, or EGL/OSMesa asked.
        if not (os.environ.get("DISPLAY") or os.environ.get("MUJOCO_GL", "").lower() in ("egl", "osmesa")):
            raise RuntimeError("no GL context here (no DISPLAY, MUJOCO_GL unset)")
        r = mujoco.Renderer(m, size, size)
        opt = mujoco.MjvOption()
        opt.geomgroup[:] = [1, 1, 1, 1, 0, 0]
        cam = mujoco.MjvCamera()
        mujoco.mjv_defaultFreeCamera(m, cam)
        cam.lookat[:] = qpos[0, -7:-4]
        cam.distance = 0.5
        for row in qpos:
            d.qpos[:] = row
            mujoco.mj_forward(m, d)
            r.update_scene(d, cam, opt)
            frames.append(r.render().copy())
        r.close()
        fig, axes = plt.subplots(rows, cols, figsize=(2.5 * cols, 2.8 * rows), squeeze=False)
        for ax in axes.flat:
            ax.axis("off")
        for ax, f, t in zip(axes.flat, frames, titles):
            ax.imshow(f)
            ax.set_title(t, fontsize=8)
    except Exception:  # no GL context on this machine: draw the geoms from their poses
        used = "matplotlib"
        fig = _matplotlib_poses(scene, qpos, titles, rows, cols)
    fig.savefig(path, dpi=90, bbox_inches="tight")
    plt.close(fig)
    return used


def _matplotlib_poses(scene, qpos, titles, rows, cols):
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
    fig = plt.figure(figsize=(2.6 * cols, 2.8 * rows))
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection
    center = qpos[0, -7:-4] + 0.0
    for k, (row, title) in enumerate(zip(qpos, titles)):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        d.qpos[:] = row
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
        ax.set_title(title, fontsize=8)
        ax.set_axis_off()
    return fig

