"""Markdown table of each converted hand: DoF, bodies, collision primitives and their fidelity.

    python experiments/report_hands.py
Fidelity = symmetric mean surface distance between each link's fitted primitive and its visual
mesh (mm), as measured by the converter (stored in hands_mjcf/<hand>/hand.json).
"""
import numpy as np

from mango_jax import hands

print("| hand | joints | bodies | collision geoms (capsule/box/sphere) | mean dist (mm) | worst link mean (mm) | worst link p95 (mm) | inertia repairs |")
print("| --- | --- | --- | --- | --- | --- | --- | --- |")
for name in hands.list_hands():
    h = hands.load_hand(name)
    c = h.meta["collision"].values()
    kinds = "/".join(str(sum(v["kind"] == k for v in c)) for k in ("capsule", "box", "sphere"))
    print(f"| {name} | {h.n_joints} | {h.mj_model.nbody - 1} | {len(c)} ({kinds}) | "
          f"{np.mean([v['mean_dist_mm'] for v in c]):.2f} | {max(v['mean_dist_mm'] for v in c):.2f} | "
          f"{max(v['p95_dist_mm'] for v in c):.2f} | {len(h.meta['repairs'])} |")
