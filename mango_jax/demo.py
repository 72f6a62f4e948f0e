"""`make demo`: the main job on the committed release, on a CPU, in a few minutes.

``python -m mango_jax demo [--object NAME] [--hands A,B] [-n 4] [--out ROOT]``: a few grasps for two
hands (a seen one and the zero-shot one by default) on a test object, synthesised by the released
field model (:func:`mango_jax.api.synthesize`), judged by the simulation test's C path, and drawn one
picture per hand with each grasp's success (``ROOT/demo/<hand>/grasps.png``, with the files of
``mango grasp`` beside it, and ``ROOT/demo/summary.json``).
``demo keypoints`` draws every converted hand's keypoints at a random pose instead (no model needed).
"""
from __future__ import annotations

import argparse
import json
import sys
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


def run_demo(out: Path, object_name: str, hand_names: list[str], n: int = 4, seed: int = 0,
             resolved: dict | None = None) -> dict:
    """:func:`mango_jax.grasp.run` for each hand on one object (C judge): ``out/<hand>/`` holds its
    grasps.npz, scenes/, grasps.png and summary.json; ``out/summary.json`` sums them up.
    ``resolved``: hand name -> ``pipeline.resolve_hand``'s result, for hands already loaded."""
    from mango_jax.assets.fileio import atomic_write
    from mango_jax.grasp import pipeline

    summary = dict(object=object_name, n=n, seed=seed, hands={})
    for name in hand_names:
        s = pipeline.run(name, object_name, n, out / name, seed=seed, backend="c",
                         resolved_hand=(resolved or {}).get(name))
        summary["hands"][name] = {k: s[k] for k in ("n_success", "success_rate", "times_s", "renderer")}
        print(f"{name}: {s['n_success']}/{n} grasps hold -> {out / name / 'grasps.png'}", flush=True)
    atomic_write(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    return summary


def main(argv: list[str] | None = None) -> int:
    argv = list(argv if argv is not None else sys.argv[1:])
    keypoints = bool(argv) and argv[0] == "keypoints"
    if keypoints:
        argv.pop(0)
    p = argparse.ArgumentParser(prog="python -m mango_jax demo" + (" keypoints" if keypoints else ""),
                                description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--object", default=None,
                   help="benchmark object 'dataset+name' or a mesh path (default: the first cmap.test object)")
    p.add_argument("--out", default=str(assets.DEFAULT_OUT), help="output root: writes OUT/demo/ (default runs)")
    p.add_argument("--seed", type=int, default=0)
    if not keypoints:
        p.add_argument("--hands", default=None,
                       help="comma-separated hands (default: the first seen hand and the first unseen one)")
        p.add_argument("-n", type=int, default=4, help="grasps per hand (default 4)")
    args = p.parse_args(argv)
    obj = args.object or assets.split_objects("cmap.test")[0]
    if not keypoints and args.n < 1:
        p.error(f"-n {args.n}: give at least one grasp")
    from mango_jax.assets.fileio import ensure_writable
    from mango_jax.grasp import pipeline
    from mango_jax.hands import HandError
    out = Path(args.out) / "demo"
    try:
        ensure_writable(out, "demo output folder (--out)")
        if keypoints:
            print(f"wrote {render_keypoints(out / 'keypoints.png', obj, args.seed)}")
            return 0
        names = (args.hands.split(",") if args.hands
                 else [assets.split_hands("seen")[0], assets.split_hands("unseen")[0]])
        # every hand resolved before the first one's grasps (and loaded once)
        hands = {name: pipeline.resolve_hand(name, pipeline.cache_root(out / name)) for name in names}
        run_demo(out, obj, names, args.n, args.seed, resolved=hands)
    except (pipeline.GraspError, HandError, ValueError, KeyError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0
