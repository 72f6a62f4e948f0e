"""What XLA_FLAGS=--xla_cpu_multi_thread_eigen=false costs an MJX rollout on the CPU
(results/cpu_hang.md): 16 mixed-quality barrett grasps on contactdb+cube_medium, evaluated twice
(the first call includes compilation). Run it once with the guard (the default) and once with
MANGO_JAX_EIGEN_THREADS=1 (multi-threaded Eigen), then compare the printed times and results:

    python experiments/cpu_eigen_cost.py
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
    print(json.dumps(dict(xla_flags=os.environ.get("XLA_FLAGS", ""), first_s=round(times[0], 1),
                          second_s=round(times[1], 1), success=int(r.success.sum()),
                          displacement=np.round(r.displacement, 4).tolist())))


if __name__ == "__main__":
    main()
