"""Probe the simulation test's closing directions on synthesised grasps of one hand.

Synthesises N grasps (CPU is fine: 16 grasps x 3000 steps take a few minutes), judges them with the
C path as the protocol does, then again with the closing directions of some joints flipped or held
(direction 0: start and target at q). A large gain from flipping says the geometric closing rule
picks the wrong side for that hand's grasps.

    python experiments/closing_probe.py --hand shadowhand --object contactdb+alarm_clock --n 16 \
        --save experiments/results/closing_probe_shadowhand.npz
    python experiments/closing_probe.py --hand shadowhand --grasps experiments/results/closing_probe_shadowhand.npz
    python experiments/closing_probe.py --hand shadowhand --n 32 --seed 11 \
        --override '{"object_surface": "hulls", "n_object_points": 4096, "n_primitive_points": 128}' \
        --save experiments/results/closing_probe_shadowhand_dense.npz

Besides the direction cases it runs the protocol with ramped servo targets (SimConfig.ramp_time)
and lists, per grasp, which links touch the object first during closing and when.
"""
from __future__ import annotations

import argparse
import dataclasses
import json

import mujoco
import numpy as np

from mango_jax import dataset, hands, sim
from mango_jax.optim import synth


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--hand", default="shadowhand")
    p.add_argument("--object", default="contactdb+alarm_clock")
    p.add_argument("--n", type=int, default=16)
    p.add_argument("--seed", type=int, default=3)
    p.add_argument("--grasps", default=None, help="npz with q (and object) instead of synthesising")
    p.add_argument("--save", default=None)
    p.add_argument("--override", default="{}", help="JSON SynthConfig fields for synthesis")
    p.add_argument("--ramps", default="0.6", help="comma-separated ramp times (s) to try")
    a = p.parse_args()
    hand = hands.load_hand(a.hand)
    if a.grasps:
        z = np.load(a.grasps)
        q, obj_name = z["q"].astype(np.float64), str(z["object"]) if "object" in z else a.object
    else:
        import jax
        obj_name = a.object
        cfg = dataclasses.replace(synth.SynthConfig(), **json.loads(a.override))
        _, og = dataset.object_geometry(obj_name, cfg)
        q = np.asarray(synth.synthesize(hand, og, jax.random.key(a.seed), a.n, cfg).q, np.float64)
        if a.save:
            np.savez(a.save, q=q.astype(np.float32), object=np.asarray(obj_name), hand=np.asarray(a.hand))
    scene = sim.make_scene(hand, obj_name)
    d0 = sim.closing_directions(scene, None, q)
    # Joints whose subtree holds several leaf links (wrist/palm-level joints) versus finger joints.
    m = scene.mj_model
    has_child = np.zeros(m.nbody, bool)
    has_child[m.body_parentid[1:]] = True
    leaf = ~has_child
    leaf[[0, scene.obj_body]] = False
    palm_level = (scene.subtree & leaf[None]).sum(1) >= 2

    def run(d, sc=scene):
        r = sim.evaluate(sc, None, q, backend="c", directions=d)
        return dict(success=int(r.success.sum()), n=len(q),
                    displacement_mm=np.round(1e3 * np.minimum(r.displacement, 9.0)).astype(int).tolist())

    cases = {"protocol rule": d0, "all flipped": -d0, "all held (0)": 0 * d0}
    if palm_level.any():
        d = d0.copy()
        d[:, palm_level] *= -1
        cases["palm-level joints flipped"] = d
        d = d0.copy()
        d[:, palm_level] = 0
        cases["palm-level joints held"] = d
        d = d0.copy()
        d[:, ~palm_level] *= -1
        cases["finger joints flipped"] = d
    print(json.dumps(dict(hand=a.hand, object=obj_name, palm_level_joints=[
        n for n, f in zip(hand.joint_names[6:], palm_level) if f])))
    for name, d in cases.items():
        print(json.dumps(dict(case=name, **run(d))), flush=True)
    for rt in [float(x) for x in a.ramps.split(",") if x]:
        ramped = sim.make_scene(hand, obj_name, sim.SimConfig(ramp_time=rt))
        print(json.dumps(dict(case=f"ramp {rt} s", **run(d0, ramped))), flush=True)
        if palm_level.any():
            d = d0.copy()
            d[:, palm_level] = 0
            print(json.dumps(dict(case=f"ramp {rt} s, palm-level joints held", **run(d, ramped))), flush=True)
    for i, touches in enumerate(first_touches(scene, q)):
        print(json.dumps(dict(grasp=i, first_touches=touches)))


def first_touches(scene, q, window: float = 0.3, n_links: int = 4):
    """Per grasp, the first links (name, time in s) to touch the object during the protocol's
    closing (C path)."""
    m, ob = scene.mj_model, scene.obj_body
    d = mujoco.MjData(m)
    out = []
    for qi in q:
        tr = sim.rollout_trajectory(scene, qi)
        seen = {}
        for t in range(int(window / scene.cfg.timestep)):
            d.qpos[:] = tr[t]
            mujoco.mj_forward(m, d)
            for c in d.contact[:d.ncon]:
                b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
                if ob in (b1, b2) and c.dist <= 0:
                    seen.setdefault(m.body(b1 if b2 == ob else b2).name, round((t + 1) * scene.cfg.timestep, 3))
        out.append(sorted(seen.items(), key=lambda kv: kv[1])[:n_links])
    return out


if __name__ == "__main__":
    main()
