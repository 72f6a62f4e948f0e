"""Command line: ``python -m mango_jax gaussians {fit,quality,sheet} ...``.

  fit [OBJECT|MESH_PATH ...] [--all] [--out DIR] [--preset gpu|cpu] [--config.KEY=VALUE ...] [--force]
      Fit Gaussians (+ both ablation variants) per object; writes DIR/<name>.npz and .ply,
      DIR/mesh_fitted/<name>.npz, DIR/point_cloud/<name>.npz (DIR default runs/gaussians; the
      committed fits are mango_jax/data/gaussians). Done objects are skipped (resume) unless their
      mesh changed. Overrides of the preset's FitConfig are checked before anything is written.
  budgets [OBJECT ...] [--all] --budgets 64,128,512 [--out DIR] [--preset cpu|gpu] [--batch B]
      Gaussians at other budgets G (ablation: accuracy against cost), one densification per object
      shared by every G: DIR/g<G>/<name>.npz (DIR default: the committed fits' folder, whose G=256
      files it leaves alone; preset default cpu, the committed fits' setting, so only G differs).
      Per (object, G) resumable; B objects per vmapped call (GPU).
  quality [--fits DIR] [--json FILE] [--markdown FILE]
      Metrics of all three methods for every fitted object in DIR (default: the committed fits);
      per-object table + summary.
  sheet [--fits DIR] --png FILE [--variants]
      Contact sheet of the primitives as oriented discs.
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from mango_jax import assets
from mango_jax import config as config_lib
from mango_jax.assets.fileio import atomic_write, ensure_writable, remove_stale_temps
from mango_jax.gaussians.io import COMMITTED, mesh_source

DEFAULT_OUT = assets.DEFAULT_OUT / "gaussians"
VARIANTS = ("mesh_fitted", "point_cloud")
PRESETS = ("gpu", "cpu")


def _file_name(name: str) -> str:
    return name.replace("/", "_")


def _fit_mesh(r: dict, fits: Path):
    """The mesh a fit of :func:`_load_all` was made from (its recorded source, else its name)."""
    from mango_jax.gaussians.mesh import load_mesh
    src = r["meta"].get("mesh_source", r["name"])
    try:
        return load_mesh(src).mesh
    except (ValueError, KeyError, FileNotFoundError) as e:
        how = ("" if "mesh_source" in r["meta"] else
               " (a fit from a mesh path made before fits recorded their path)")
        raise ValueError(f"{fits / (r['stem'] + '.npz')}: cannot load the mesh it was fitted to, "
                         f"{src!r}{how}: {str(e).strip(chr(34))}; refit it with `python -m mango_jax "
                         f"gaussians fit MESH_PATH --out {fits}`") from None


def _mean_median(x) -> dict:
    """Mean and median of the finite values; NaN (no warning) where a method has none."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    return {"mean": float(x.mean()) if x.size else float("nan"),
            "median": float(np.median(x)) if x.size else float("nan")}


def _config(args):
    """The preset's FitConfig with the --config overrides (ValueError on a bad key or value)."""
    from mango_jax.gaussians import config
    cfg = config.cpu_config() if args.preset == "cpu" else config.default_config()
    return config.override(cfg, args.overrides)


def cmd_fit(args) -> int:
    import jax
    from tqdm import tqdm
    from mango_jax.gaussians import config as cfgmod, fit, io, variants
    from mango_jax.gaussians.mesh import load_mesh

    targets = list(args.objects)
    if args.all:
        targets += assets.all_objects()
    if not targets:
        raise SystemExit("fit: give object names / mesh paths, or --all for the 87 benchmark objects")
    cfg = _config(args)
    out = ensure_writable(Path(args.out), "Gaussians output folder")
    for d in (out, *(out / v for v in VARIANTS)):
        remove_stale_temps(d)   # left by a job killed mid-write; this run owns the folder
    want = json.loads(json.dumps(cfgmod.to_dict(cfg)))
    print(f"gaussians fit: {len(targets)} objects -> {out}; preset={args.preset} "
          f"devices={jax.devices()}", flush=True)
    todo, stale, loaded = [], 0, {}
    for t in targets:
        stem = _file_name(Path(t).stem if Path(t).suffix else t)
        done = (out / f"{stem}.npz").is_file() and (out / f"{stem}.ply").is_file() and all(
            (out / v / f"{stem}.npz").is_file() for v in VARIANTS)
        if done and not args.force:
            # a mesh that changed since its fit (new repair, edited file) is refit, not skipped;
            # one that no longer loads goes to the fit loop, which reports it
            meta = io.load_npz(out / f"{stem}.npz")[1]["meta"]
            recorded = meta.get("mesh_sha256")
            if meta.get("config") != want:
                # keeping a fit made under other settings would mix configs in one folder
                diff = sorted(k for k in set(want) | set(meta.get("config") or {})
                              if want.get(k) != (meta.get("config") or {}).get(k))
                raise ValueError(f"{out / (stem + '.npz')} was fitted with a different config "
                                 f"(differs in {diff}); pass --force to refit it, or a new --out")
            try:
                loaded[t] = load_mesh(t)
            except (ValueError, KeyError, FileNotFoundError):
                loaded[t] = None
            if loaded[t] is not None and recorded == loaded[t].sha256:
                continue
            stale += 1
        todo.append(t)
    print(f"{len(targets) - len(todo)} already done, {len(todo)} to fit ({stale} stale: mesh changed)",
          flush=True)
    failures = []
    for t in tqdm(todo, desc="gaussians", unit="obj"):
        try:
            mi = loaded.get(t) or load_mesh(t)   # loaded above when checked for staleness
        except (ValueError, KeyError, FileNotFoundError) as e:
            failures.append((t, str(e)))
            tqdm.write(f"skip {t}: {e}")
            continue
        stem = _file_name(mi.name)
        timings: dict = {}
        t0 = time.perf_counter()
        prim = fit.fit_mesh(mi, cfg, timings=timings)
        timings["total"] = time.perf_counter() - t0
        meta = {"config_name": args.preset, "config": cfgmod.to_dict(cfg), "timings": timings,
                "mesh_sha256": mi.sha256, "mesh_source": mesh_source(t), "repairs": list(mi.repairs),
                "date": datetime.datetime.now().isoformat(timespec="seconds"),
                "backend": jax.default_backend(), "jax": jax.__version__, "host": platform.node()}
        g = cfg.select.budget
        vmeta = {"budget": g, "seed": cfg.seed, "mesh_sha256": mi.sha256}
        io.save_npz(out / "mesh_fitted" / f"{stem}.npz", variants.mesh_fitted(mi.mesh, g, cfg.seed),
                    name=mi.name, kind="mesh_fitted", meta=vmeta)
        io.save_npz(out / "point_cloud" / f"{stem}.npz", variants.point_cloud(mi.mesh, g, cfg.seed),
                    name=mi.name, kind="point_cloud", has_covariance=False, meta=vmeta)
        io.save_ply(out / f"{stem}.ply", prim)
        io.save_npz(out / f"{stem}.npz", prim, name=mi.name, kind="gaussians", meta=meta)  # last: marks done
        tqdm.write(f"{mi.name}: {timings['total']:.1f} s (densify {timings['densify']:.1f}, "
                   f"refine {timings['refine']:.1f}), {timings['n_active'][0]} active before selection")
    for t, e in failures:
        print(f"FAILED {t}: {e}", file=sys.stderr)
    return 1 if failures else 0


def _budget_todo(targets, budgets, out: Path, cfg, force: bool):
    """[(target, MeshInput, [G still to fit])] for targets missing any budget (a file fitted with
    another config raises ValueError unless force; a changed mesh is refitted)."""
    from mango_jax.gaussians import config as cfgmod, io
    from mango_jax.gaussians.mesh import load_mesh
    todo = []
    for t in targets:
        mi = load_mesh(t)
        stem = _file_name(mi.name)
        missing = []
        for g in budgets:
            f = out / f"g{g}" / f"{stem}.npz"
            if not f.is_file() or force:
                missing.append(g)
                continue
            meta = io.load_npz(f)[1]["meta"]
            want = json.loads(json.dumps(cfgmod.to_dict(cfgmod.override(cfg, {"select.budget": g}))))
            if meta.get("config") != want:
                raise ValueError(f"{f} was fitted with a different config; pass --force to refit it, "
                                 "or a new --out")
            if meta.get("mesh_sha256") != mi.sha256:
                missing.append(g)
        if missing:
            todo.append((t, mi, missing))
    return todo


def cmd_budgets(args) -> int:
    import jax
    from tqdm import tqdm
    from mango_jax.gaussians import config as cfgmod, fit, io

    targets = list(args.objects) + (assets.all_objects() if args.all else [])
    if not targets:
        raise SystemExit("budgets: give object names / mesh paths, or --all for the 87 benchmark objects")
    budgets = sorted({int(b) for b in args.budgets.split(",") if b.strip()})
    if not budgets or min(budgets) < 1:
        raise ValueError(f"--budgets {args.budgets!r}: give positive integers, e.g. 64,128,512")
    cfg = _config(args)
    out = ensure_writable(Path(args.out), "Gaussians output folder")
    for g in budgets:
        ensure_writable(out / f"g{g}", "Gaussians budget folder")
        remove_stale_temps(out / f"g{g}")
    todo = _budget_todo(targets, budgets, out, cfg, args.force)
    print(f"gaussians budgets {budgets}: {len(targets)} objects -> {out}/g<G>; {len(targets) - len(todo)} "
          f"done, {len(todo)} to fit; preset={args.preset} devices={jax.devices()}", flush=True)
    bar = tqdm(total=len(todo), desc="budgets", unit="obj")
    for i in range(0, len(todo), args.batch):
        chunk = todo[i:i + args.batch]
        # the batch's union of missing budgets (a done file is rewritten identically, up to floats)
        need = sorted({g for _, _, m in chunk for g in m})
        # pad to a full batch with the last object: one compilation serves every batch
        mis = [mi for _, mi, _ in chunk] + [chunk[-1][1]] * (args.batch - len(chunk))
        timings: dict = {}
        t0 = time.perf_counter()
        res = fit.fit_budgets(mis, cfg, tuple(need), timings=timings)
        dt = time.perf_counter() - t0
        for j, (_, mi, missing) in enumerate(chunk):
            n_act = timings["n_active"][j]
            for g in missing:
                cg = cfgmod.override(cfg, {"select.budget": g})
                meta = {"config_name": args.preset, "config": cfgmod.to_dict(cg),
                        "timings": {"densify": timings["densify"] / args.batch,
                                    "budget": timings["per_budget"][g] / args.batch,
                                    "batch": args.batch, "batch_total": dt, "n_active": [n_act]},
                        "n_active": n_act, "n_filled": max(0, g - n_act), "budgets_fitted_together": need,
                        "mesh_sha256": mi.sha256, "repairs": list(mi.repairs),
                        "date": datetime.datetime.now().isoformat(timespec="seconds"),
                        "backend": jax.default_backend(), "jax": jax.__version__, "host": platform.node()}
                io.save_npz(out / f"g{g}" / f"{_file_name(mi.name)}.npz", res[g][j], name=mi.name,
                            kind="gaussians", meta=meta)
            bar.update(1)
        bar.write(f"{', '.join(mi.name for _, mi, _ in chunk)}: {dt:.1f} s for G {need}")
    bar.close()
    return 0


def _load_all(out: Path):
    from mango_jax.gaussians import io
    rows = []
    if not out.is_dir():
        raise FileNotFoundError(f"no Gaussians folder {out}; run `python -m mango_jax gaussians fit`")
    # final files only: a hidden ".name.XXXXXXXX.npz" is a temp file of a killed write
    for f in sorted(p for p in out.glob("*.npz") if not p.name.startswith(".")):
        p, info = io.load_npz(f)
        entry = {"stem": f.stem, "name": info["name"], "gaussians": p, "meta": info["meta"]}
        for v in VARIANTS:
            vf = out / v / f.name
            if vf.is_file():
                entry[v] = io.load_npz(vf)[0]
        rows.append(entry)
    return rows


METRIC_COLS = ("dist_mm_mean", "coverage", "normal_deg_mean", "thickness_ratio", "size_curv_spearman",
               "size_curv_spearman_vertex")


def cmd_quality(args) -> int:
    from tqdm import tqdm
    from mango_jax.gaussians import quality

    out = Path(args.fits)
    for path, what in ((args.json, "--json file"), (args.markdown, "--markdown file")):
        if path:
            ensure_writable(path, what, is_dir=False)
    rows = _load_all(out)
    if not rows:
        raise SystemExit(f"quality: no fitted objects in {out}; run `python -m mango_jax gaussians fit` first")
    result = {}
    meshes = [_fit_mesh(r, out) for r in rows]    # every mesh found before any metric runs
    for r, mesh in zip(tqdm(rows, desc="quality", unit="obj"), meshes):
        result[r["name"]] = {m: quality.metrics(r[m], mesh) for m in ("gaussians",) + VARIANTS if m in r}
        result[r["name"]]["seconds"] = r["meta"].get("timings", {}).get("total")
    methods = ("gaussians",) + VARIANTS
    summary = {}
    for m in methods:
        vals = {c: [v[m][c] for v in result.values() if m in v] for c in METRIC_COLS}
        summary[m] = {c: _mean_median(x) for c, x in vals.items()}
    secs = [v["seconds"] for v in result.values() if v.get("seconds") is not None]
    payload = {"summary": summary, "objects": result, "seconds_per_object_mean": float(np.mean(secs)) if secs else None}
    if args.json:
        atomic_write(Path(args.json), json.dumps(payload, indent=1, sort_keys=True))
    lines = ["| method | " + " | ".join(METRIC_COLS) + " |", "|---" * (len(METRIC_COLS) + 1) + "|"]
    for m in methods:
        lines.append(f"| {m} | " + " | ".join(f"{summary[m][c]['mean']:.3g} ({summary[m][c]['median']:.3g})"
                                               for c in METRIC_COLS) + " |")
    per = ["| object | " + " | ".join(f"{m[:2]} {c}" for c in ("dist_mm_mean", "coverage", "normal_deg_mean")
                                       for m in methods) + " | s |",
           "|---" * (3 * len(methods) + 2) + "|"]
    for name, v in result.items():
        cells = [f"{v[m][c]:.3g}" if m in v else "-" for c in ("dist_mm_mean", "coverage", "normal_deg_mean")
                 for m in methods]
        per.append(f"| {name} | " + " | ".join(cells) + f" | {v.get('seconds') or 0:.1f} |")
    text = "\n".join(lines) + "\n\nPer object (ga = Gaussians, me = mesh-fitted, po = point cloud):\n\n" + "\n".join(per)
    print("\n".join(lines))
    if args.markdown:
        atomic_write(Path(args.markdown), text + "\n")
    return 0


def cmd_sheet(args) -> int:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mango_jax.gaussians import quality

    ensure_writable(args.png, "--png file", is_dir=False)
    rows = _load_all(Path(args.fits))
    if args.limit:
        rows = rows[:args.limit]
    methods = ("gaussians",) + VARIANTS if args.variants else ("gaussians",)
    per_row = 1 if args.variants else 10
    n = len(rows) * len(methods)
    cols = len(methods) * (2 if args.variants else 1) if args.variants else per_row
    nrows = int(np.ceil(n / cols))
    fig = plt.figure(figsize=(cols * 1.6, nrows * 1.6), dpi=args.dpi)
    for i, (r, m) in enumerate((r, m) for r in rows for m in methods):
        if m not in r:
            continue
        ax = fig.add_subplot(nrows, cols, i + 1, projection="3d")
        quality.draw_discs(ax, r[m], title=r["name"].split("+")[-1] + ("" if m == "gaussians" else f"\n{m}"))
    fig.tight_layout(pad=0.2)
    Path(args.png).parent.mkdir(parents=True, exist_ok=True)
    tmp = str(args.png) + ".tmp.png"
    fig.savefig(tmp)
    os.replace(tmp, args.png)
    print(f"wrote {args.png} ({len(rows)} objects)")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mango_jax gaussians", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    f = sub.add_parser("fit", help="fit Gaussians and both variants")
    f.add_argument("objects", nargs="*", help="benchmark names (dataset+name) or mesh paths")
    f.add_argument("--all", action="store_true", help="every benchmark object (assets.all_objects())")
    f.add_argument("--out", default=str(DEFAULT_OUT), help=f"output folder (default {DEFAULT_OUT})")
    f.add_argument("--preset", choices=PRESETS, default="gpu",
                   help="gpu: full-resolution defaults; cpu: small 2-core setting")
    f.add_argument("--force", action="store_true", help="refit objects that are already done")
    b = sub.add_parser("budgets", help="Gaussians at other budgets G (one densification per object)")
    b.add_argument("objects", nargs="*", help="benchmark names (dataset+name) or mesh paths")
    b.add_argument("--all", action="store_true", help="every benchmark object (assets.all_objects())")
    b.add_argument("--budgets", default="64,128,512", help="comma-separated G (default 64,128,512)")
    b.add_argument("--out", default=str(COMMITTED),
                   help=f"root of the g<G> folders (default {COMMITTED}, where the trainer looks)")
    b.add_argument("--preset", choices=PRESETS, default="cpu",
                   help="cpu (default): the committed G=256 fits' setting, so only G differs; gpu")
    b.add_argument("--batch", type=int, default=1, help="objects per vmapped call (GPU: 8-16)")
    b.add_argument("--force", action="store_true", help="refit objects that are already done")
    q = sub.add_parser("quality", help="metrics of all three methods")
    q.add_argument("--fits", default=str(COMMITTED), help="fitted objects (default: the committed)")
    q.add_argument("--json")
    q.add_argument("--markdown")
    s = sub.add_parser("sheet", help="contact sheet of oriented discs")
    s.add_argument("--fits", default=str(COMMITTED), help="fitted objects (default: the committed)")
    s.add_argument("--png", required=True)
    s.add_argument("--variants", action="store_true", help="one row per object: all three methods")
    s.add_argument("--limit", type=int, default=0)
    s.add_argument("--dpi", type=int, default=100)
    args, rest = ap.parse_known_args(argv)
    try:
        args.overrides = config_lib.parse_cli_overrides(rest)
        if args.cmd not in ("fit", "budgets") and args.overrides:
            raise ValueError(f"{args.cmd} takes no --config overrides")
        if args.cmd in ("fit", "budgets"):
            _config(args)    # checked before anything is written
        if args.cmd == "budgets" and args.batch < 1:
            raise ValueError("--batch must be >= 1")
    except ValueError as e:
        ap.error(str(e))
    try:
        return {"fit": cmd_fit, "budgets": cmd_budgets, "quality": cmd_quality,
                "sheet": cmd_sheet}[args.cmd](args)
    except (ValueError, FileNotFoundError) as e:   # OutputPathError, BadFileError included
        print(f"error: {e}", file=sys.stderr)
        return 2
