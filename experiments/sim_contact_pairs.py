"""Why MJX and MuJoCo C part on synthesised grasps: the hand-object contacts each collider makes at
the same pose. For pool grasps (``sim_agreement_pool_grasps.npz``) at the grasp pose (before any
step), the contacts with dist <= 0 per geom pair from C (``mj_collision``, native CCD) and from MJX
(``mjx.collision``), summed per pair of geom types. Kinematics and collision only, so a CPU does it in
minutes (one MJX compilation per hand).

    python experiments/sim_contact_pairs.py --hands shadowhand --objects 2 \\
        --labels experiments/results/pool_cpu_mjx/sim_agreement_pool.json --out experiments/results/sim_contact_pairs.json

--labels: a ``sim_agreement_pool.py`` output whose per-hand files say which grasps MJX has judged
(those are taken, with their labels, so the contacts can be set beside the disagreements); without it,
or for a hand MJX has not judged there, the first grasps of each object in pack order.
--hand-collision hulls: the hand as its links' mesh hulls (the robust test's hand_hulls variant);
MJX's mesh-mesh collision then compiles for minutes per hand on a CPU.
"""
from __future__ import annotations

import argparse
import collections
import json
from pathlib import Path

import mujoco
import numpy as np

from mango_jax import sim
from mango_jax.assets.fileio import atomic_write
from mango_jax.sim.controller import check_inputs, closing_directions_np, grasp_states

RESULTS = Path(__file__).resolve().parent / "results"


def _type(m, g: int) -> str:
    return mujoco.mjtGeom(m.geom_type[g]).name.removeprefix("mjGEOM_").lower()


def _pairs(geom: np.ndarray, dist: np.ndarray) -> collections.Counter:
    """Touching contacts (dist <= 0) per sorted geom pair."""
    return collections.Counter(tuple(sorted(map(int, geom[j]))) for j in np.flatnonzero(dist <= 0))


def c_pairs(m, d, qpos) -> collections.Counter:
    """C's touching contacts per geom pair with the model ``m`` posed at ``qpos`` (no step)."""
    mujoco.mj_resetData(m, d)
    d.qpos[:] = qpos
    mujoco.mj_kinematics(m, d)
    mujoco.mj_collision(m, d)
    return _pairs(d.contact.geom[:d.ncon], d.contact.dist[:d.ncon])


def hand_contacts(pk: dict, hand: str, labels: Path | None, n_obj: int, per_obj: int,
                  hand_collision: str = "primitives") -> dict:
    import jax
    from mujoco import mjx

    @jax.jit
    def mjx_collide(mx, qpos):
        d = mjx.make_data(mx).replace(qpos=qpos)
        d = mjx.collision(mx, mjx.kinematics(mx, d))
        # MJX (3.x) deprecates ``Data.contact`` and names ``_impl.contact`` as its replacement
        return d._impl.contact.dist, d._impl.contact.geom

    hi = list(pk["hands"]).index(hand)
    ids = np.flatnonzero(pk["hand"] == hi)
    q_all = pk["q"][ids, :pk["hand_nq"][hi]].astype(np.float64)
    obj = pk["obj"][ids]
    f = None if labels is None else labels.with_name(f"{labels.stem}.{hand}.npz")
    z = dict(np.load(f)) if f is not None and f.is_file() else None
    if z is not None and (z["done_mjx"] & z["done_c"]).any():
        take = z["done_mjx"] & z["done_c"]
    else:
        z, take = None, np.ones(len(ids), bool)
    by_type = collections.defaultdict(lambda: collections.Counter())
    rows = []
    for o in list(dict.fromkeys(obj[take]))[:n_obj]:
        sc = sim.make_scene(hand, str(pk["objects"][o]), sim.SimConfig(), hand_collision=hand_collision)
        m, d = sc.mj_model, mujoco.MjData(sc.mj_model)
        g = np.flatnonzero(take & (obj == o))[:per_obj]
        q = check_inputs(sc, q_all[g])
        qpen = grasp_states(sc, q, closing_directions_np(sc, q))[2]
        for k, i in enumerate(g):
            cp = c_pairs(m, d, qpen[k])
            dist, geom = (np.asarray(x) for x in mjx_collide(sc.mjx_model, qpen[k]))
            mp = _pairs(geom, dist)
            for p in set(cp) | set(mp):
                t = "-".join(sorted((_type(m, p[0]), _type(m, p[1]))))
                by_type[t].update(pairs=1, contacts_c=cp[p], contacts_mjx=mp[p],
                                  only_c=int(cp[p] > 0 and mp[p] == 0), only_mjx=int(mp[p] > 0 and cp[p] == 0))
            row = dict(pool_index=int(i), object=str(pk["objects"][o]), contacts_c=sum(cp.values()),
                       contacts_mjx=sum(mp.values()), pairs_c=len(cp), pairs_mjx=len(mp))
            if z is not None:
                row |= dict(success_c=int(z["success_c"][i]), success_mjx=int(z["success_mjx"][i]))
            rows.append(row)
        print(f"{hand} {pk['objects'][o]}: {len(g)} grasps", flush=True)
    tot = {k: sum(r[k] for r in rows) for k in ("contacts_c", "contacts_mjx", "pairs_c", "pairs_mjx")}
    out = dict(n=len(rows), hand_collision=hand_collision, **tot, by_geom_types={t: dict(c) for t, c in sorted(by_type.items())}, grasps=rows)
    if z is not None:
        dis = [r for r in rows if r["success_c"] != r["success_mjx"]]
        out["mjx_holds_c_fails"] = sum(r["success_mjx"] == 1 for r in dis)
        out["c_holds_mjx_fails"] = sum(r["success_c"] == 1 for r in dis)
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--grasps", type=Path, default=RESULTS / "sim_agreement_pool_grasps.npz")
    p.add_argument("--hands", default=None, help="comma-separated (default: every hand in --grasps)")
    p.add_argument("--objects", type=int, default=2, help="objects per hand")
    p.add_argument("--per-object", type=int, default=50, help="grasps per object at most")
    p.add_argument("--labels", type=Path, default=None, help="a sim_agreement_pool.py JSON (see above)")
    p.add_argument("--hand-collision", default="primitives", choices=sim.HAND_COLLISIONS,
                   help="the hand's collision geoms (sim.make_scene)")
    p.add_argument("--out", type=Path, default=None, help="JSON (default: print only)")
    a = p.parse_args(argv)
    pk = dict(np.load(a.grasps))
    packed = [str(h) for h in pk["hands"]]
    hands = a.hands.split(",") if a.hands else packed
    if bad := set(hands) - set(packed):
        raise SystemExit(f"--hands: {sorted(bad)} are not in {a.grasps} (it has {packed})")
    res = {}
    for h in hands:      # written after every hand (a hand's MJX compilation can take minutes)
        res[h] = hand_contacts(pk, h, a.labels, a.objects, a.per_object, a.hand_collision)
        print(h, json.dumps({k: v for k, v in res[h].items() if k != "grasps"}), flush=True)
        if a.out:
            atomic_write(a.out, json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
