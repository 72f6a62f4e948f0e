"""Where MJX holds Table I grasps that MuJoCo C drops: the hand-object contacts each collider makes
at the grasp pose, on round objects against the others (``judge_gap_by_shape.py`` found the gap
MJX - C largest on round objects for three hands and absent for barrett).

For each hand, the Table I files of one seed: on every round object and as many others, the first
grasps of each file, set at their grasp pose (hand at q, object at rest, before any step). The touching
contacts (dist <= 0) of C (``mj_collision``) and of MJX (``mjx.collision``) are counted per
grasp and split by the grasp's two labels. Kinematics and collision only, so a CPU does it in a
few minutes (one MJX compilation per hand).

    python -m experiments.judge_gap_contacts --results experiments/results/table1_v3r4 --seed 0 \\
        --per-object 20 --out experiments/results/judge_gap_contacts.json
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from judge_gap_by_shape import judged_files, study_args, study_objects  # noqa: E402
from sim_contact_pairs import _pairs, c_pairs  # noqa: E402

from mango_jax import sim  # noqa: E402
from mango_jax.assets.fileio import atomic_write  # noqa: E402
from mango_jax.sim.controller import check_inputs, closing_directions_np, grasp_states  # noqa: E402


def hand_rows(results: Path, hand: str, objs: list[str], seed: int, per_obj: int) -> list[dict]:
    """One row per grasp: object, round or not, both labels, touching contacts of C and MJX."""
    import jax
    from mujoco import mjx

    @jax.jit
    def mjx_collide(mx, qpos):
        d = mjx.collision(mx, mjx.kinematics(mx, mjx.make_data(mx).replace(qpos=qpos)))
        return d._impl.contact.dist, d._impl.contact.geom

    rows = []
    for obj, is_round, z in judged_files(results, hand, objs, seed):
        sc = sim.make_scene(hand, obj)
        m, d = sc.mj_model, mujoco.MjData(sc.mj_model)
        q = check_inputs(sc, z["q"][:per_obj].astype(np.float64))
        qpen = grasp_states(sc, q, closing_directions_np(sc, q))[2]
        for k in range(len(q)):
            cp = c_pairs(m, d, qpen[k])
            dist, geom = (np.asarray(x) for x in mjx_collide(sc.mjx_model, qpen[k]))
            mp = _pairs(geom, dist)
            rows.append(dict(object=obj, round=is_round, success_c=int(z["success_c"][k]),
                             success_mjx=int(z["success_mjx"][k]), contacts_c=sum(cp.values()),
                             contacts_mjx=sum(mp.values()), pairs_c=len(cp), pairs_mjx=len(mp)))
        print(f"{hand} {obj}: {len(q)} grasps", flush=True)
    return rows


def summary(rows: list[dict]) -> dict:
    """Mean touching contacts per grasp by (round, label pair), and their counts."""
    out = {}
    for rnd in (True, False):
        for name, pick in (("all", lambda r: True),
                           ("mjx_only", lambda r: r["success_mjx"] and not r["success_c"]),
                           ("c_only", lambda r: r["success_c"] and not r["success_mjx"]),
                           ("both", lambda r: r["success_c"] and r["success_mjx"])):
            sel = [r for r in rows if r["round"] == rnd and pick(r)]
            if sel:
                out[f"{'round' if rnd else 'other'}|{name}"] = dict(
                    grasps=len(sel), contacts_c=round(float(np.mean([r["contacts_c"] for r in sel])), 2),
                    contacts_mjx=round(float(np.mean([r["contacts_mjx"] for r in sel])), 2),
                    pairs_c=round(float(np.mean([r["pairs_c"] for r in sel])), 2),
                    pairs_mjx=round(float(np.mean([r["pairs_mjx"] for r in sel])), 2))
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    study_args(ap)
    ap.add_argument("--per-object", type=int, default=20)
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args(argv)
    rnd, other, objs, hands = study_objects(a)
    res = {}
    for h in hands:
        rows = hand_rows(a.results, h, objs, a.seed, a.per_object)
        res[h] = dict(summary=summary(rows), grasps=rows)
        print(json.dumps({"hand": h, **res[h]["summary"]}), flush=True)
    if a.out:
        atomic_write(a.out, json.dumps(dict(seed=a.seed, round_objects=rnd, other_objects=other,
                                            per_object=a.per_object, hands=res), indent=1))


if __name__ == "__main__":
    main()
