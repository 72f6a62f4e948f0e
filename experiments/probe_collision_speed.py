"""Probe: MJX env-steps/s of each hand's collision model grasping a convex object, per primitive set.

    python experiments/probe_collision_speed.py [--batch 4096] [--steps 200] [--kinds capsule,box,sphere]

Builds hand (fitted primitives of the given kinds) + a free object (convex hull of a cmap object,
<= 64 vertices), position actuators on every joint, gravity off, 5 ms step, 4 solver iterations,
and times jit(vmap(scan(mjx.step))) from a pose with the hand around the object. Also times MuJoCo C
on one core (mujoco.rollout, 1 thread) on the same model. Prints JSON lines.
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import trimesh
from mujoco import mjx

from mango_jax import assets, hands
from mango_jax.hands import collision, mjcf


def scene(hand_dir: Path, obj_name: str, iterations: int) -> mujoco.MjModel:
    spec = hands.load_spec(hand_dir)
    spec.option.timestep = 0.005
    spec.option.gravity = [0, 0, 0]
    spec.option.iterations = iterations
    spec.option.ls_iterations = iterations
    mesh = trimesh.load(assets.object_path(obj_name), force="mesh")
    hull = mesh.convex_hull
    if len(hull.vertices) > 64:
        hull = trimesh.convex.convex_hull(hull.simplify_quadric_decimation(face_count=120))
    spec.add_mesh(name="obj", uservert=hull.vertices.astype(np.float32).ravel().tolist())
    b = spec.worldbody.add_body(name="object", pos=[0, 0, 0])
    hull.density = 500.0
    ev, vec = np.linalg.eigh(hull.moment_inertia)
    b.explicitinertial = True
    b.mass, b.ipos, b.inertia = float(hull.mass), hull.center_mass, ev
    b.iquat = [1, 0, 0, 0] if np.allclose(vec, np.eye(3)) else mjcf._quat(vec * np.sign(np.linalg.det(vec)))
    b.add_freejoint()
    b.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname="obj", contype=1, conaffinity=2,
               friction=[3.0, 0.005, 0.0001], density=500)
    for g in spec.geoms:
        if g.contype:
            g.friction = [3.0, 0.005, 0.0001]
    for j in spec.joints:
        if j.type in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            a = spec.add_actuator(name=f"a_{j.name}", target=j.name,
                                  trntype=mujoco.mjtTrn.mjTRN_JOINT)
            a.set_to_position(kp=20.0, kv=1.0)
            j.armature = 0.01
    return spec.compile()


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--batch", type=int, default=4096)
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--object", default="contactdb+cylinder_small")
    p.add_argument("--iterations", type=int, default=4)
    p.add_argument("--kinds", default="capsule,box,sphere;capsule")
    p.add_argument("--hands", default="barrett,allegro,shadowhand")
    a = p.parse_args()
    dev = jax.devices()[0]
    for kinds in a.kinds.split(";"):
        cfg = hands.ConvertConfig(fit=collision.FitConfig(kinds=tuple(kinds.split(","))))
        for name in a.hands.split(","):
            with tempfile.TemporaryDirectory() as tmp:
                out = hands.convert(assets.hand_urdf(name), Path(tmp) / name, cfg)
                m = scene(out, a.object, a.iterations)
            d = mujoco.MjData(m)
            # Hand 10 cm above the object, joints mid-range: a pose where contacts can happen.
            d.qpos[2] = 0.10
            mujoco.mj_forward(m, d)
            mx = mjx.put_model(m)
            dx = mjx.put_data(m, d)

            def run(dx):
                def body(dx, _):
                    return mjx.step(mx, dx), None
                return jax.lax.scan(body, dx, None, length=a.steps)[0]

            batch = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (a.batch,) + x.shape), dx)
            # GPU work: on a CPU with jaxlib 0.10, batches this large can hang (sim.mjx_batch.chunk_size)
            f = jax.jit(jax.vmap(run))
            t0 = time.perf_counter()
            f(batch).qpos.block_until_ready()
            compile_s = time.perf_counter() - t0
            t0 = time.perf_counter()
            out_d = f(batch)
            out_d.qpos.block_until_ready()
            mjx_sps = a.batch * a.steps / (time.perf_counter() - t0)
            # MuJoCo C, one thread.
            from mujoco import rollout
            state = np.zeros((1, mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS)))
            mujoco.mj_getState(m, d, state[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
            nroll = 64
            t0 = time.perf_counter()
            rollout.rollout(m, mujoco.MjData(m), np.repeat(state, nroll, 0), nstep=a.steps)
            c_sps = nroll * a.steps / (time.perf_counter() - t0)
            print(json.dumps(dict(hand=name, kinds=kinds, ngeom=m.ngeom, nv=m.nv,
                                  batch=a.batch, mjx_steps_per_s=round(mjx_sps),
                                  c_1core_steps_per_s=round(c_sps), compile_s=round(compile_s, 1),
                                  nan=bool(np.isnan(np.asarray(out_d.qpos)).any()),
                                  device=f"{dev.platform}:{dev.device_kind}")), flush=True)


if __name__ == "__main__":
    main()
