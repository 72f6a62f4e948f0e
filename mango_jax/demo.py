"""`make demo`: every converted hand at a random pose beside an object, as one picture
(``python -m mango_jax demo --object NAME [--out ROOT]`` writes ``ROOT/demo/keypoints.png``).

Until the grasp pipeline exists this shows what the foundation provides: converted hands, MJX
forward kinematics of their keypoints, and a loaded, repaired object.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import jax
import numpy as np

from mango_jax import assets
from mango_jax.assets.fileio import atomic_path


def render_keypoints(out: Path, object_name: str, seed: int = 0) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mango_jax import hands, objects
    from mango_jax.hands import kinematics

    obj = objects.load_object(object_name)
    pts, _ = objects.surface_samples(obj, 3000, seed=seed)
    centre = pts.mean(0)
    names = hands.list_hands()
    if not names:
        raise SystemExit(f"no converted hands in {hands.hands_root()}; run `make hands`, or point "
                         f"${hands.HANDS_ENV} at a folder of converted hands")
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
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight")
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m mango_jax demo", description=__doc__)
    p.add_argument("--object", required=True, help="benchmark object 'dataset+name' or a mesh path")
    p.add_argument("--out", default=str(assets.DEFAULT_OUT),
                   help="output root: writes OUT/demo/keypoints.png (default runs)")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    print(f"wrote {render_keypoints(Path(args.out) / 'demo' / 'keypoints.png', args.object, args.seed)}")
    return 0

