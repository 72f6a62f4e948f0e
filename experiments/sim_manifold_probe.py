"""Is MJX's contact manifold why it holds grasps that MuJoCo C drops? Judge the agreement pool with
MJX keeping at most K contact points per geom pair (the K deepest; the others are moved out of
contact), then set its labels beside C's and MJX's own.

At the grasp pose MJX puts about 3 touching points on each box-mesh or mesh-mesh pair where C's
native CCD puts about 1.5 (``sim_contact_pairs.py``). If that is the cause, MJX with K = 1 should
hold about as often as C, and agree with C more than MJX does, on the same grasps.

    python experiments/sim_manifold_probe.py --k 1 -- --hands shadowhand --n 240 --chunk 12 \\
        --block 6 --judges mjx --threads 2 --start-from experiments/results \\
        --out /tmp/probe_k1/sim_agreement_pool.json

Everything after ``--`` goes to ``sim_agreement_pool.py``; give it an --out of its own (its MJX
columns are the capped MJX) and ``--start-from`` a folder whose pool files hold C but not MJX
(``experiments/results``). The cap is a diagnostic, not a protocol setting: it is applied by
wrapping MJX's collision driver for this process (MJX 3.x, ``mujoco.mjx._src``), and the JSON
records it as ``mjx_contacts_per_pair`` for each hand it judged.

    python experiments/sim_manifold_probe.py --report experiments/results/pool_cpu_mjx_k1 \\
        experiments/results/pool_cpu_mjx_k2 --native experiments/results/pool_cpu_mjx

prints, per probe folder and source, the successes of C, MPR and the capped MJX, their agreement, the
one-sided disagreements and the end-state contacts, and on the grasps MJX's own manifold judged too
(--native) how many of its holds that C drops the cap keeps (nothing is judged).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


def cap_pairs(contact, k: int):
    """contact: MJX Contact [n] -> the same with all but each geom pair's k deepest points moved
    to dist = 1 m (outside any margin, so they make no constraint). Ties go to the lower index."""
    import jax.numpy as jnp
    n = contact.dist.shape[0]
    if n == 0:
        return contact
    g = contact.geom
    same = (g[:, None, 0] == g[None, :, 0]) & (g[:, None, 1] == g[None, :, 1])       # [n, n]
    i = jnp.arange(n)
    d = contact.dist
    deeper = (d[None, :] < d[:, None]) | ((d[None, :] == d[:, None]) & (i[None, :] < i[:, None]))
    drop = (same & deeper).sum(1) >= k
    return contact.replace(dist=jnp.where(drop, jnp.ones_like(d), d))


def install(k: int) -> None:
    """Wrap the collision step MJX's forward pass calls (looked up at call time) for this process."""
    from mujoco.mjx._src import collision_driver
    orig = collision_driver.collision

    def collision(m, d):
        d = orig(m, d)
        return d.tree_replace({"_impl.contact": cap_pairs(d._impl.contact, k)})

    collision_driver.collision = collision


def report(folders: list[Path], native: Path | None, hand: str = "shadowhand", first: int | None = None) -> None:
    import numpy as np
    from sim_agreement_pool import select
    nat = np.load(native / f"sim_agreement_pool.{hand}.npz") if native else None
    for f in folders:
        z = np.load(f / f"sim_agreement_pool.{hand}.npz")
        done = z["done_mjx"] & z["done_c"] & z["done_mpr"]
        parts = [("", done)] if first is None else [(f" first {first}", done & select(z["source"], first)),
                                                    (f" after the first {first}", done & ~select(z["source"], first))]
        for part, d in parts:
            for name, m in (("all", d), ("candidate", d & (z["source"] == 0)), ("baseline", d & (z["source"] == 1))):
                if not m.any():
                    continue
                c, k, mpr = (z[f"success_{j}"][m] for j in ("c", "mjx", "mpr"))
                print(f"{f.name}{part} {name}: n {int(m.sum())}  C {int(c.sum())}  MPR {int(mpr.sum())}  capped MJX {int(k.sum())}"
                      f"  agree capped-C {(k == c).mean():.4f}  C-MPR {(c == mpr).mean():.4f}"
                      f"  capped holds C drops {int((k > c).sum())}  C holds capped drops {int((c > k).sum())}"
                      f"  end contacts capped {z['ncon_mjx'][m].mean():.2f}  C {z['ncon_c'][m].mean():.2f}")
                if nat is not None and (b := m & nat["done_mjx"]).any():
                    c, k, n = z["success_c"][b], z["success_mjx"][b], nat["success_mjx"][b]
                    only = (n == 1) & (c == 0)
                    print(f"  with MJX's own manifold on {int(b.sum())}: own {int(n.sum())}, agree own-C {(n == c).mean():.4f};"
                          f" of {int(only.sum())} it holds and C drops, the cap keeps {int((only & (k == 1)).sum())}")
        if nat is not None and (o := nat["done_mjx"] & ~done).any():
            print(f"  MJX's own manifold on the {int(o.sum())} grasps it judged outside this probe: own "
                  f"{int(nat['success_mjx'][o].sum())}, C {int(nat['success_c'][o].sum())}")


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    split = argv.index("--") if "--" in argv else len(argv)
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--k", type=int, default=1, help="contact points kept per geom pair (>= 1)")
    p.add_argument("--report", type=Path, nargs="+", default=None, help="probe output folders: compare, judge nothing")
    p.add_argument("--native", type=Path, default=None, help="with --report: a pool folder judged by MJX's own manifold")
    p.add_argument("--hand", default="shadowhand", help="with --report: the hand whose per-grasp files are read")
    p.add_argument("--first", type=int, default=None, help="with --report: figures on the grasps --n FIRST "
                   "selects and on the rest apart (a K picked on the first ones, tested on the rest)")
    a = p.parse_args(argv[:split])
    if a.report:
        report(a.report, a.native, a.hand, a.first)
        return 0
    rest = argv[split + 1:]
    if a.k < 1:
        raise SystemExit(f"--k must be at least 1 (got {a.k})")
    if "--out" not in rest:
        raise SystemExit("give sim_agreement_pool.py an --out of its own after --, so the capped MJX "
                         "labels do not mix with MJX's own")
    out = Path(rest[rest.index("--out") + 1])
    if out.is_file() and (ks := {r["mjx_contacts_per_pair"] for r in json.loads(out.read_text()).values()
                                 if "mjx_contacts_per_pair" in r}) - {a.k}:
        raise SystemExit(f"{out} holds MJX labels judged with {sorted(ks)} points per pair, not --k {a.k}; "
                         "give this K an --out of its own (a resume would mix the two)")
    install(a.k)
    import sim_agreement_pool
    rc = sim_agreement_pool.main(rest)
    if out.is_file():
        res = json.loads(out.read_text())
        for r in res.values():      # the hands MJX judged here (the others are copied C results)
            if r.get("n"):
                r["mjx_contacts_per_pair"] = a.k
        from mango_jax.assets.fileio import atomic_write
        atomic_write(out, json.dumps(res, indent=1))
    return rc


if __name__ == "__main__":
    raise SystemExit(main())
