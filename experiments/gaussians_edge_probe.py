"""Edge share of the fitted Gaussians on a generated 6 cm cube, for config variants (CPU, test budget).

Each argument is NAME=JSON of dotted FitConfig overrides on top of the test budget
(``gaussians.config.tiny_config()``, as in tests/test_gaussians.py); prints one JSON line per
variant: share of primitives within 20% of the half-side from an edge (the band is 36% of the
face area), and the median largest scale there and mid-face.

    python -m experiments.gaussians_edge_probe 'base={}' 'plain={"select.suppress": 0}'
"""
import json
import sys
import time

import numpy as np
import trimesh

from mango_jax.gaussians import config, fit
from mango_jax.gaussians.mesh import load_mesh

TEST_CFG = config.tiny_config()
mesh = trimesh.creation.box((0.06, 0.06, 0.06))
variants = {k: json.loads(v) for k, v in (a.split("=", 1) for a in sys.argv[1:])}

for name, upd in variants.items():
    cfg = config.override(TEST_CFG, upd)
    t = time.time()
    p = fit.fit_mesh(load_mesh(mesh, "cube"), cfg)
    x = np.sort(np.abs(p.means / 0.03), 1)
    share = float(np.mean(x[:, 1] > 0.8))
    s = p.scales[:, 2]
    edge = x[:, 1] > 0.8
    print(json.dumps(dict(variant=name, edge_share=round(share, 3), seconds=round(time.time() - t, 1),
                          size_edge_mm=round(1e3 * float(np.median(s[edge])) if edge.any() else -1, 2),
                          size_mid_mm=round(1e3 * float(np.median(s[~edge])), 2))), flush=True)
