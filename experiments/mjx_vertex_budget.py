"""What the object's hull vertex bound costs MJX, and what it changes (issue 18 item 6, a CPU proxy).

On an 8-hull object the MJX rollout is 5-6x slower than on a one-hull cube (RESULTS "Protocol v2
on an 8-hull object"). MJX collides a box or mesh with a hull by a separating-axis test over every
face axis ((F1 + F2) x (V1 + V2) dot products) and every edge pair (E1 x E2), all padded, with no
early out; a 32-vertex hull has about 60 faces and 90 edges. This script re-decomposes one object
with tighter vertex bounds and measures, per hand and bound:

* the time of kinematics plus MJX's collision pass, and of one full step (``mjx.step``), each
  ``steps`` times in a loop, jitted and vmapped over B grasp poses, on this
  machine (FLOP ratios carry to a GPU; absolute times do not);
* the C judge's labels on the same grasps, against the nominal 32-vertex bound (what the change
  would do to the benchmark's numbers);
* the hulls' volume against the nominal ones.

    python -m experiments.mjx_vertex_budget --hands barrett,allegro --vertices 32,16,12 --batch 16
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from mango_jax.assets.fileio import atomic_write


def _timed(f, *args, repeats: int = 5) -> tuple[float, float]:
    """(seconds of the first call, compilation included; median seconds of the next ``repeats``)."""
    import jax
    t = time.perf_counter()
    jax.block_until_ready(f(*args))
    first = time.perf_counter() - t
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(f(*args))
        ts.append(time.perf_counter() - t)
    return first, float(np.median(ts))


def measure(hand: str, obj: str, vertices: int, q: np.ndarray, batch: int, steps: int) -> dict:
    """Times (on the first ``batch`` grasps) and C labels (on all) for one (hand, vertex bound);
    q [B, Q] grasps."""
    import jax
    import jax.numpy as jnp
    from mujoco import mjx

    from mango_jax import objects, sim
    from mango_jax.sim import controller

    dec = None if vertices == objects.DecompositionConfig().max_vertices_per_hull else \
        objects.DecompositionConfig(max_vertices_per_hull=vertices)
    scene = sim.make_scene(hand, obj, decomposition=dec)
    dirs = controller.closing_directions_np(scene, q)
    _, ctrl, qpen = controller.grasp_states(scene, q, dirs)
    mx = scene.mjx_model
    d0 = mjx.make_data(mx)
    dt = mx.qpos0.dtype
    qpen, ctrl = jnp.asarray(qpen[:batch], dt), jnp.asarray(ctrl[:batch], dt)

    def looped(f):
        """f(d) -> scalar, run ``steps`` times per grasp at slightly moved poses (so nothing is
        hoisted out of the loop, and the time compares with ``steps`` calls of mjx.step)."""
        @jax.jit
        def g(qp):
            def one(x):
                return jax.lax.fori_loop(0, steps, lambda i, acc: acc + f(
                    d0.replace(qpos=x + i.astype(dt) * 1e-7)), jnp.zeros((), dt))
            return jax.vmap(one)(qp)
        return g

    collide = looped(lambda d: mjx.collision(mx, mjx.kinematics(mx, d))._impl.contact.dist.sum())

    @jax.jit
    def run(qp, u):
        def one(x, c):
            d = d0.replace(qpos=x, ctrl=c)
            return jax.lax.fori_loop(0, steps, lambda i, d: mjx.step(mx, d), d).qpos
        return jax.vmap(one)(qp, u)

    c_first, t_col = _timed(collide, qpen)
    s_first, t_run = _timed(run, qpen, ctrl)
    labels = sim.evaluate(scene, None, q, backend="c", nthread=os.cpu_count()).success
    hulls = objects.convex_decomposition(objects.load_object(obj), dec or objects.DecompositionConfig())
    return dict(hand=hand, vertices=vertices, timed_batch=int(qpen.shape[0]), labelled=len(q),
                hulls=scene.n_hulls,
                max_hull_vertices=int(max(len(h.vertices) for h in hulls)),
                hull_volume_cm3=round(float(sum(h.volume for h in hulls)) * 1e6, 2),
                kinematics_collision_ms=round(t_col / steps * 1e3, 2),
                step_ms=round(t_run / steps * 1e3, 2),
                compile_s=round(c_first - t_col + s_first - t_run, 1),
                labels=labels.astype(int).tolist())


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--hands", default="barrett,allegro")
    p.add_argument("--object", default="ycb+mustard_bottle")
    p.add_argument("--vertices", default="32,16,12")
    p.add_argument("--batch", type=int, default=16, help="grasp poses per timed call")
    p.add_argument("--grasps", type=int, default=64, help="grasps the C judge labels per setting")
    p.add_argument("--steps", type=int, default=10, help="mjx.step calls per timed call")
    p.add_argument("--out", default="experiments/results/mjx_vertex_budget.json")
    a = p.parse_args()
    from mango_jax.sim import grasps as sim_grasps

    rows = []
    for hand in a.hands.split(","):
        q, _ = sim_grasps.mixed_grasps(hand, a.object, a.grasps, seed=0)
        base = None
        for v in (int(x) for x in a.vertices.split(",")):
            r = measure(hand, a.object, v, np.asarray(q), a.batch, a.steps)
            lab = np.asarray(r.pop("labels"))
            base = lab if base is None else base
            r.update(success=round(float(lab.mean()), 3), same_label_as_first=round(float((lab == base).mean()), 3))
            rows.append(r)
            print(json.dumps(r), flush=True)
    out = dict(object=a.object, batch=a.batch, steps=a.steps, grasps=a.grasps, rows=rows,
               device="this machine's CPU", cpu=os.cpu_count())
    atomic_write(Path(a.out), json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
