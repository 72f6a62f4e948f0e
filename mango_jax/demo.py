"""`make demo`: every converted hand at a random pose beside an object, as one picture.

Until the grasp pipeline exists this shows what the foundation provides: converted hands, MJX
forward kinematics of their keypoints, and a loaded, repaired object.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import jax
import numpy as np


def render_keypoints(out: Path, object_name: str, seed: int = 0) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from . import hands, kinematics, objects

    obj = objects.load_object(object_name)
    pts, _ = objects.surface_samples(obj, 3000, seed=seed)
    centre = pts.mean(0)
    names = hands.list_hands()
    if not names:
        raise SystemExit("no converted hands in hands_mjcf/; run `make hands`")
    fig = plt.figure(figsize=(4.2 * len(names), 4.4))
    key = jax.random.PRNGKey(seed)
    for i, name in enumerate(names):
        hand = hands.load_hand(name)
        key, k_q = jax.random.split(key)
        q = np.array(kinematics.sample_q(k_q, hand))
        # Random joints; wrist rotated at random and placed 12 cm from the object's centre.
        q[:3] = centre + np.array([0.0, 0.0, 0.12]) + 0.02 * np.asarray(
            jax.random.normal(k_q, (3,)))
        kp = np.asarray(kinematics.keypoints_world(hand.mjx_model, hand.keypoints, q))
        ax = fig.add_subplot(1, len(names), i + 1, projection="3d")
        ax.scatter(*pts.T, s=1, c="0.6", alpha=0.4)
        ax.scatter(*kp.T, s=6, c=hand.keypoints.body, cmap="tab20")
        allp = np.concatenate([pts, kp])
        mid, half = allp.mean(0), (allp.max(0) - allp.min(0)).max() / 2
        ax.set_xlim(mid[0] - half, mid[0] + half)
        ax.set_ylim(mid[1] - half, mid[1] + half)
        ax.set_zlim(mid[2] - half, mid[2] + half)
        ax.set_title(f"{name}: {hand.keypoints.local.shape[0]} keypoints, {hand.n_joints} joints",
                     fontsize=9)
        ax.set_axis_off()
    fig.suptitle(f"object {obj.name} (grey) and hand keypoints at random poses (colour = link)")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=110, bbox_inches="tight")
    tmp.replace(out)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m mango_jax demo", description=__doc__)
    p.add_argument("--object", required=True, help="benchmark object 'dataset+name' or a mesh path")
    p.add_argument("--out", default="runs/demo/keypoints.png")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    print(f"wrote {render_keypoints(Path(args.out), args.object, args.seed)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
