"""Write grasps of mixed quality (``mango_jax.sim.grasps.mixed_grasps``) for one hand and object.

    python -m experiments.sim_grasps --hand barrett --object contactdb+cube_medium --n 64 --out g.npz
"""
from __future__ import annotations

import argparse

import numpy as np

from mango_jax.sim.grasps import mixed_grasps


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--hand", required=True)
    p.add_argument("--object", required=True)
    p.add_argument("--n", type=int, default=64)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True)
    a = p.parse_args()
    q, tag = mixed_grasps(a.hand, a.object, a.n, a.seed)
    np.savez(a.out, q=q, tag=tag)
    print(f"wrote {a.out}: q {q.shape}")


if __name__ == "__main__":
    main()
