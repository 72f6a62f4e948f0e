"""Time Gaussian fitting (all four stages) per object, one at a time and batched (vmap over objects).

    python experiments/bench_gaussians.py --n 8 --batch 4 --json experiments/results/bench_gaussians_gpu.json

--config gpu (default) is the full-resolution setting; --config cpu the small 2-core one. The first call
of each shape compiles; it is timed separately and excluded from the per-object numbers.
Prints one JSON object (also written to --json).
"""
from __future__ import annotations

import argparse
import datetime
import json
import platform
import time
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=8, help="objects to time (first N of assets.all_objects())")
    ap.add_argument("--batch", type=int, default=4, help="objects per vmapped call (0: skip batched run)")
    ap.add_argument("--config", choices=("gpu", "cpu"), default="gpu")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--json", default="")
    args = ap.parse_args(argv)

    import jax
    from mango_jax import assets
    from mango_jax.gaussians import config, fit
    from mango_jax.gaussians.mesh import load_mesh

    cfg = config.cpu_config() if args.config == "cpu" else config.default_config()
    cfg = config.override(cfg, dict(s.split("=", 1) for s in args.set))
    names = assets.all_objects()[:args.n]
    meshes = [load_mesh(n) for n in names]
    print(f"devices={jax.devices()} config={args.config} objects={len(names)}", flush=True)

    t = time.perf_counter()
    fit.fit_mesh(meshes[0], cfg)
    compile_single = time.perf_counter() - t
    single = []
    for m in meshes:
        tm: dict = {}
        t = time.perf_counter()
        fit.fit_mesh(m, cfg, timings=tm)
        single.append({"name": m.name, "seconds": time.perf_counter() - t,
                       **{k: v for k, v in tm.items() if k != "n_active"}})
        print(f"{m.name}: {single[-1]['seconds']:.2f} s", flush=True)
    result = {
        "date": datetime.datetime.now().isoformat(timespec="seconds"), "host": platform.node(),
        "devices": [str(d) for d in jax.devices()], "jax": jax.__version__, "config": args.config,
        "overrides": args.set, "render_size": cfg.render.size, "n_views": cfg.render.n_views,
        "densify_iters": cfg.densify.iters, "refine_iters": cfg.refine.iters, "capacity": cfg.densify.capacity,
        "first_call_seconds_incl_compile": compile_single, "single": single,
        "seconds_per_object_single": sum(s["seconds"] for s in single) / len(single),
    }
    b = min(args.batch, len(meshes))
    if b > 1:
        t = time.perf_counter()
        fit.fit_meshes(meshes[:b], cfg)
        compile_batch = time.perf_counter() - t
        n_full = (len(meshes) // b) * b
        t = time.perf_counter()
        for i in range(0, n_full, b):
            fit.fit_meshes(meshes[i:i + b], cfg)
        batched = (time.perf_counter() - t) / n_full
        result.update(batch=b, first_batch_seconds_incl_compile=compile_batch,
                      seconds_per_object_batched=batched)
    text = json.dumps(result, indent=1)
    print(text)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
