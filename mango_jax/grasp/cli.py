"""``python -m mango_jax grasp --hand H --object O [-n 64] --out DIR [--preset tiny|cpu|gpu]
[--restarts K] [--config.KEY=VALUE ...]``: grasps of any hand on any object (:mod:`mango_jax.grasp.pipeline`).
``--config.*`` overrides the Gaussian fit's config (``mango_jax.gaussians.config``)."""
from __future__ import annotations

import argparse
import json
import sys

PRESETS = ("auto", "tiny", "cpu", "gpu")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m mango_jax grasp",
        description="Convert the hand (if new), fit the object's Gaussians (if new), synthesise n "
                    "grasps with the released field model, judge them in the simulation test; "
                    "writes DIR/grasps.npz, DIR/scenes/*.xml, DIR/grasps.png, DIR/summary.json.")
    p.add_argument("--hand", required=True,
                   help="converted hand name or folder, URDF path, or folder holding one URDF")
    p.add_argument("--object", required=True, help="benchmark name 'dataset+name' or a mesh path")
    p.add_argument("-n", type=int, default=64, help="number of grasps (default 64)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--backend", default="auto", choices=("auto", "c", "mjx"),
                   help="simulation test backend (auto: MJX on a GPU, MuJoCo C otherwise)")
    p.add_argument("--preset", default="auto", choices=PRESETS,
                   help="Gaussian fit preset (auto: gpu with an accelerator, else cpu; tiny: tests)")
    p.add_argument("--release", default=None, help="field model release (default: the packaged one)")
    p.add_argument("--restarts", type=int, default=1,
                   help="starts per grasp, the lowest final energy kept (default 1; 4 costs 4x the "
                        "synthesis and held more grasps on the training objects, see RESULTS.md)")
    args, rest = p.parse_known_args(argv)
    from mango_jax import config as config_lib
    from mango_jax.grasp import pipeline
    from mango_jax.hands.urdf import HandError
    try:
        overrides = config_lib.parse_cli_overrides(rest)
        from mango_jax.gaussians import config as gcfg
        base = {"tiny": gcfg.tiny_config, "cpu": gcfg.cpu_config, "gpu": gcfg.default_config}
        if args.preset == "auto":
            from mango_jax.sim import default_backend
            cfg = gcfg.default_config() if default_backend() == "mjx" else gcfg.cpu_config()
        else:
            cfg = base[args.preset]()
        cfg = gcfg.override(cfg, overrides)
        summary = pipeline.run(args.hand, args.object, args.n, args.out, fit_cfg=cfg,
                               seed=args.seed, backend=args.backend, release=args.release,
                               restarts=args.restarts)
    except (pipeline.GraspError, HandError, ValueError, FileNotFoundError, KeyError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(json.dumps({k: summary[k] for k in ("hand", "object", "n", "n_success", "success_rate",
                                              "times_s")}))
    return 0
