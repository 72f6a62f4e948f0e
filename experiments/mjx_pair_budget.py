"""How many geom pairs per collision group MJX must test so that no contact is lost
(``SimConfig.max_geom_pairs``, MJX's broad phase: it keeps, per pair of geom types, the
``max_geom_pairs`` pairs of smallest bounding-sphere distance and skips the rest).

Without it MJX tests every hand geom against every object hull slot at every step (shadowhand:
200 pairs, most of them box or capsule against a 32-vertex hull), which is what makes a grasp on
an 8-hull object far slower than on a one-hull cube. The budget that loses nothing is measured on
the MuJoCo C path: replay grasps of a Table I folder (``sim.rollout_trajectory``, the whole
protocol), and at every ``--stride``-th step rank each group's hand-object pairs by bounding-sphere
distance (as MJX does) and record the rank of every pair C finds in contact. The largest rank + 1
is the smallest budget that keeps all of those contacts. Prints one JSON line per hand.

    python -m experiments.mjx_pair_budget --results experiments/results/table1_v3r4 \
        --split ycb_novel.test --per-hand 24 --stride 10 --out runs/mjx_pair_budget.json
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import mujoco
import numpy as np

from mango_jax import assets, sim
from mango_jax.assets.fileio import atomic_write
from mango_jax.eval import table1


def pair_groups(m: mujoco.MjModel, obj_body: int) -> dict:
    """{(type_a, type_b): [(hand geom, object geom)]} of the pairs that can collide, grouped by
    geom type as MJX groups them (the lower type first)."""
    obj = [g for g in range(m.ngeom) if m.geom_bodyid[g] == obj_body]
    groups: dict = {}
    for h in range(m.ngeom):
        if h in obj:
            continue
        for o in obj:
            if not ((m.geom_contype[h] & m.geom_conaffinity[o]) or (m.geom_contype[o] & m.geom_conaffinity[h])):
                continue
            a, b = sorted((int(m.geom_type[h]), int(m.geom_type[o])))
            groups.setdefault((a, b), []).append((h, o))
    return groups


def contact_ranks(m: mujoco.MjModel, d: mujoco.MjData, groups: dict) -> dict:
    """{group: ranks (0 = nearest by bounding-sphere distance) of the pairs in contact} at d."""
    out = {}
    touching = {tuple(sorted((int(c.geom1), int(c.geom2)))) for c in d.contact[:d.ncon]}
    for key, pairs in groups.items():
        p = np.asarray(pairs)
        dist = np.linalg.norm(d.geom_xpos[p[:, 0]] - d.geom_xpos[p[:, 1]], axis=1) \
            - m.geom_rbound[p[:, 0]] - m.geom_rbound[p[:, 1]]
        rank = np.empty(len(p), int)
        rank[np.argsort(dist, kind="stable")] = np.arange(len(p))
        out[key] = [int(rank[i]) for i, (h, o) in enumerate(pairs) if tuple(sorted((h, o))) in touching]
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", required=True, help="a Table I folder (eval run --out)")
    ap.add_argument("--split", default="ycb_novel.test")
    ap.add_argument("--hands", default="shadowhand,allegro,barrett,sharpawave")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--per-hand", type=int, default=24, help="grasps per hand, spread over the objects")
    ap.add_argument("--stride", type=int, default=10, help="every n-th simulation step is checked")
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    objs = assets.split_objects(a.split)
    report = {}
    for hand in a.hands.split(","):
        ranks: dict = {}
        n_pairs: dict = {}
        n = 0
        for k in range(a.per_hand):
            obj = objs[k % len(objs)]
            path = table1.result_path(Path(a.results), hand, a.split, obj, a.seed)
            if not path.is_file():
                raise SystemExit(f"{path} not found: --results must hold {hand}'s {a.split} files of seed {a.seed}")
            q = np.load(path)["q"][k // len(objs)]
            scene = sim.make_scene(hand, obj)
            m = scene.mj_model
            d = mujoco.MjData(m)
            groups = pair_groups(m, scene.obj_body)
            traj = sim.rollout_trajectory(scene, q)
            for t in range(0, len(traj), a.stride):
                d.qpos[:] = traj[t]
                mujoco.mj_forward(m, d)
                for key, r in contact_ranks(m, d, groups).items():
                    ranks.setdefault(key, []).extend(r)
            for key, pairs in groups.items():
                n_pairs[key] = max(n_pairs.get(key, 0), len(pairs))
            n += 1
        name = lambda key: "-".join(mujoco.mjtGeom(t).name[7:].lower() for t in key)
        row = {"hand": hand, "grasps": n, "stride": a.stride, "groups": {
            name(key): {"pairs": n_pairs[key], "contacts_seen": len(r),
                        "budget_keeping_all": (max(r) + 1) if r else 0,
                        "rank_p99": float(np.percentile(r, 99)) if r else None}
            for key, r in ((key, ranks.get(key, [])) for key in n_pairs)}}
        report[hand] = row
        print(json.dumps(row), flush=True)
    if a.out:
        atomic_write(a.out, json.dumps(report, indent=1) + "\n")


if __name__ == "__main__":
    main()
