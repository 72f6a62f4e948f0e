"""CLI of the simulation test: ``python -m mango_jax sim --hand H --object O --grasps G.npz``."""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from mango_jax import assets
from mango_jax import hands as hands_lib
from mango_jax.assets.fileio import atomic_write, ensure_writable, load_npz
from mango_jax.sim.judge import evaluate, rollout_trajectory
from mango_jax.sim.render import render_strip
from mango_jax.sim.scene import make_scene


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m mango_jax sim",
                                description="Run the grasp simulation test on a file of grasps.")
    p.add_argument("--hand", required=True, help="converted hand: a name in the hands root or a folder")
    p.add_argument("--object", required=True, help="object: dataset+name or a mesh path")
    p.add_argument("--grasps", required=True, help=".npz with q [B, Q]")
    p.add_argument("--backend", default="auto", choices=["auto", "mjx", "c"])
    p.add_argument("--render", type=int, default=None, metavar="I",
                   help="render grasp I's rollout as an image strip")
    p.add_argument("--out", default=str(assets.DEFAULT_OUT),
                   help="output root: --render writes OUT/sim/<hand>_<object>_grasp<I>.png")
    p.add_argument("--json", default=None, help="write per-grasp results to this file")
    args = p.parse_args(argv)
    try:
        q = load_npz(args.grasps, ("q",), "grasps file")["q"]
        if q.ndim != 2:
            raise ValueError(f"grasps file {args.grasps}: q has shape {q.shape}; it needs [B, Q]")
        # outputs and the render index are checked here: a failure after the simulation loses it
        if args.render is not None and not 0 <= args.render < len(q):
            raise ValueError(f"--render {args.render}: {args.grasps} holds {len(q)} grasps "
                             f"(valid: 0..{len(q) - 1})")
        if args.json:
            ensure_writable(args.json, "--json results file", is_dir=False)
        if args.render is not None:
            ensure_writable(Path(args.out) / "sim", "--render image folder")
        scene = make_scene(args.hand, args.object)
        t = time.perf_counter()
        r = evaluate(scene, None, q, backend=args.backend)
        dt = time.perf_counter() - t
    except (ValueError, KeyError, FileNotFoundError, hands_lib.HandError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"{args.hand} / {args.object}: {len(q)} grasps, backend {r.backend}, {dt:.1f} s "
          f"({len(q) / dt:.1f} grasps/s), step {scene.cfg.timestep * 1e3:g} ms")
    print(f"{'i':>4} {'success':>7} {'disp_mm':>8} {'contacts':>8} {'pen_mm':>7} {'diverged':>8}")
    for i in range(len(q)):
        print(f"{i:>4} {str(bool(r.success[i])):>7} {1e3 * min(r.displacement[i], 9.99):>8.1f} "
              f"{r.contact_count[i]:>8d} {1e3 * r.penetration[i]:>7.2f} {str(bool(r.diverged[i])):>8}")
    s = r.summary()
    print(f"success rate {s['success_rate']:.3f} ({int(r.success.sum())}/{len(q)}), "
          f"diverged {s['diverged']}, mean penetration {s['mean_penetration_mm']:.2f} mm")
    if args.json:
        atomic_write(Path(args.json), json.dumps({k: np.asarray(getattr(r, k)).tolist() for k in
                                                  ("success", "displacement", "contact_count",
                                                   "penetration", "diverged")}))
    if args.render is not None:
        vscene = make_scene(args.hand, args.object, visual=_has_visual_assets(scene.hand))
        path = Path(args.out) / "sim" / f"{scene.hand.name}_{scene.obj_name}_grasp{args.render}.png"
        path.parent.mkdir(parents=True, exist_ok=True)
        used = render_strip(vscene, rollout_trajectory(vscene, q[args.render]), path)
        print(f"wrote {path} (grasp {args.render}, renderer {used})")
    return 0


def _has_visual_assets(hand) -> bool:
    try:
        hand.spec(visual=True).compile()
        return True
    except Exception:
        return False
