"""What the CPU settings of results/cpu_hang.md cost an MJX rollout: 16 mixed-quality barrett grasps
on contactdb+cube_medium (below the LAPACK split line, so the chunk cap of sim.mjx_batch does not
act), evaluated twice (the first call includes compilation). Run it with the package's defaults,
with XLA's CPU pool of one (NPROC=1) and with multi-threaded Eigen, then compare the printed
times and results:

    python experiments/cpu_eigen_cost.py
    NPROC=1 python experiments/cpu_eigen_cost.py
    MANGO_JAX_EIGEN_THREADS=1 python experiments/cpu_eigen_cost.py
"""
import json
import os
import time

import numpy as np

from mango_jax import sim
from mango_jax.sim import grasps as sim_grasps


def main() -> None:
    q, _ = sim_grasps.mixed_grasps("barrett", "contactdb+cube_medium", 16, 7, min_bodies=3)
    sc = sim.make_scene("barrett", "contactdb+cube_medium", sim.SimConfig(chunk=16))
    times = []
    for _ in range(2):
        t = time.perf_counter()
        r = sim.evaluate(sc, None, q, backend="mjx")
        times.append(time.perf_counter() - t)
    print(json.dumps(dict(xla_flags=os.environ.get("XLA_FLAGS", ""), nproc=os.environ.get("NPROC"),
                          first_s=round(times[0], 1), second_s=round(times[1], 1),
                          success=int(r.success.sum()),
                          displacement=np.round(r.displacement, 4).tolist())))


if __name__ == "__main__":
    main()
