"""Table II's G variants, their inputs: quality of the Gaussians at G = 64 / 128 / 256 / 512 over the
87 objects, and what each fit cost, as a results record.

    python -m mango_jax gaussians budgets --all --budgets 64,128,512      # the fits (committed)
    for g in 64 128 512; do python -m mango_jax gaussians quality --fits mango_jax/data/gaussians/g$g \
        --json experiments/results/gaussians_quality_g$g.json; done
    python experiments/gaussians_budgets_report.py --record experiments/results/records/gaussians_budgets.json
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from mango_jax import assets
from mango_jax.eval import records
from mango_jax.gaussians import io

RESULTS = Path(__file__).resolve().parent / "results"
FITS = assets.package_data("gaussians")
COLS = ("dist_mm_mean", "coverage", "normal_deg_mean", "thickness_ratio", "size_curv_spearman")


def budget_row(g: int) -> tuple[list, dict]:
    q = json.loads((RESULTS / ("gaussians_quality.json" if g == 256 else f"gaussians_quality_g{g}.json")).read_text())
    s = q["summary"]["gaussians"]
    if g == 256:        # the committed fits: one fit per G (all four stages)
        secs = dict(fit_s_per_object=q["seconds_per_object_mean"])
    else:               # budgets: one densification shared by the three G, then each G's own stages
        t = [io.load_npz(p)[1]["meta"]["timings"] for p in sorted((FITS / f"g{g}").glob("*.npz"))]
        secs = dict(densify_s=float(np.mean([x["densify"] for x in t])),
                    own_stages_s=float(np.mean([x["budget"] for x in t])), objects=len(t))
    row = [g, len(q["objects"])] + [f"{s[c]['mean']:.3g} ({s[c]['median']:.3g})" for c in COLS]
    row.append(f"{secs['fit_s_per_object']:.1f} (full fit)" if g == 256 else
               f"{secs['densify_s']:.1f} shared + {secs['own_stages_s']:.1f}")
    return row, dict(summary=s, **secs)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--record", type=Path, required=True)
    a = p.parse_args(argv)
    rows, numbers = [], {}
    for g in (64, 128, 256, 512):
        r, n = budget_row(g)
        rows.append(r)
        numbers[str(g)] = n
    records.write_record(
        a.record, command="python experiments/gaussians_budgets_report.py --record " + str(a.record),
        device="2-core CPU (this machine), cpu preset", numbers=numbers,
        columns=["G", "objects", "centre to mesh, mm", "coverage (2 sigma)", "normal error, deg",
                 "thickness s1/s3", "size-curvature rho", "fit s / object"], rows=rows)
    print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
