"""Per-object load/repair and convex-decomposition summary -> experiments/results/objects.md.

Reads decompositions from the committed cache (mango_jax/data/convex); objects not yet there are
listed as missing (run `python -m mango_jax objects decompose --all --out mango_jax/data/convex`).
Usage: python experiments/objects_report.py [--out experiments/results/objects.md]
"""
import argparse
import datetime
import json
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from mango_jax import assets, objects
from mango_jax.objects import decompose, mass


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--out", type=Path, default=Path("experiments/results/objects.md"))
    args = p.parse_args()
    cfg = objects.DecompositionConfig()
    committed, _ = objects.cache_dirs()
    rows, missing = [], []
    for name in tqdm(assets.all_objects(), desc="objects"):
        t = time.perf_counter()
        obj = objects.load_object(name)
        t_load = time.perf_counter() - t
        m = obj.mesh
        raw = assets.object_path(name)
        path = committed / decompose._cache_name(obj, cfg)
        row = {"name": name, "faces": len(m.faces), "watertight": m.is_watertight,
               "bodies": int(m.body_count), "area_over_hull_area": m.area / m.convex_hull.area,
               "repairs": "; ".join(obj.repairs) or "-", "load_s": t_load,
               "surface_volume": m.volume, "hull_volume": m.convex_hull.volume, "file": raw.name}
        if path.is_file():
            hulls = objects.load_hulls(path)
            with np.load(path) as z:
                meta = json.loads(str(z["meta"]))
            union = mass._union(hulls).volume
            row.update(hulls=len(hulls), verts=[len(h.vertices) for h in hulls], union=union,
                       coacd_s=meta.get("seconds", float("nan")), kb=path.stat().st_size / 1024)
        else:
            missing.append(name)
        rows.append(row)

    done = [r for r in rows if "hulls" in r]
    wt = [r for r in done if r["watertight"]]
    err_wt = np.array([(r["union"] - r["surface_volume"]) / r["surface_volume"] for r in wt])
    lines = [
        "# Objects: load, repair, convex decomposition",
        "",
        f"Date: {datetime.date.today()}. Machine: 2-core CPU shared with other jobs (load avg ~9),"
        " so times are upper bounds.",
        "Commands: `python -m mango_jax objects decompose --all --out mango_jax/data/convex` "
        "(OMP_NUM_THREADS=1), then `python experiments/objects_report.py`.",
        f"Config: `{cfg}` (key {cfg.key()}).",
        "",
        "## Summary",
        f"- objects: {len(rows)}; watertight after repair: {sum(r['watertight'] for r in rows)}; "
        f"decomposed (in committed cache): {len(done)}; missing: {len(missing)} {missing if missing else ''}",
        f"- load+repair time: median {np.median([r['load_s'] for r in rows]):.2f} s, "
        f"max {max(r['load_s'] for r in rows):.2f} s",
    ]
    if done:
        hv = [v for r in done for v in r["verts"]]
        lines += [
            f"- hulls per object: min {min(r['hulls'] for r in done)}, median "
            f"{np.median([r['hulls'] for r in done]):.0f}, max {max(r['hulls'] for r in done)} "
            f"(bound {cfg.max_hulls}); vertices per hull: median {np.median(hv):.0f}, max {max(hv)} "
            f"(bound {cfg.max_vertices_per_hull})",
            f"- CoACD time per object: median {np.median([r['coacd_s'] for r in done]):.1f} s, "
            f"max {max(r['coacd_s'] for r in done):.1f} s, total {sum(r['coacd_s'] for r in done) / 60:.1f} min",
            f"- cache size: {sum(r['kb'] for r in done):.0f} KiB for {len(done)} objects",
        ]
    if len(err_wt):
        lines += [f"- decomposition volume error (union of hulls vs exact mesh volume), watertight objects "
                  f"only (n={len(err_wt)}): median |err| {np.median(np.abs(err_wt)):.1%}, "
                  f"max |err| {np.abs(err_wt).max():.1%}"]
    lines += [
        "- open meshes have no exact volume: their surface is missing patches (surface area / hull area"
        " column; a closed convex-ish object would be near 1), so the table gives the union volume"
        " against the convex-hull volume and the (meaningless) open-surface integral for reference."
        " mass_properties uses the union for them.",
        "- finding: 75 of 87 shared meshes are open after repair. The ones decimated by the shared asset pipeline"
        " (upstream STL > 6000 faces) have cracks and missing patches (e.g. ycb+cracker_box keeps"
        " ~half its box surface, contactdb+piggy_bank ~13%), consistent with decimating the STL"
        " triangle soup without merging its vertices first. `make assets` (mango_jax.assets) merges"
        " vertices before decimating; its test shows a decimated STL stays watertight.",
        "",
        "## Per object",
        "| object | faces | watertight | bodies | area/hull area | hulls | verts/hull (max) | union vol (cm^3) "
        "| mesh vol (cm^3) | union/mesh - 1 | hull vol (cm^3) | union/hull | coacd s | repairs |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        if "hulls" in r:
            dec = (f"{r['hulls']} | {max(r['verts'])} | {r['union'] * 1e6:.1f} | {r['surface_volume'] * 1e6:.1f}"
                   f"{'' if r['watertight'] else ' (open)'} | "
                   f"{(r['union'] / r['surface_volume'] - 1):+.1%}{'' if r['watertight'] else ' (n/a)'} | "
                   f"{r['hull_volume'] * 1e6:.1f} | {r['union'] / r['hull_volume']:.2f} | {r['coacd_s']:.1f}")
        else:
            dec = f"- | - | - | {r['surface_volume'] * 1e6:.1f} | - | {r['hull_volume'] * 1e6:.1f} | - | -"
        lines.append(f"| {r['name']} | {r['faces']} | {'yes' if r['watertight'] else 'no'} | {r['bodies']} | "
                     f"{r['area_over_hull_area']:.2f} | {dec} | {r['repairs']} |")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines[:16]))


if __name__ == "__main__":
    main()
