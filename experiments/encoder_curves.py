"""Robot-encoder runs compared at equal steps from their training logs (metrics.jsonl).

Runs of different length or on different cards stop at different steps, so their final
evaluations do not compare; the logged batch metrics at the same step do. Prints, per run and
step, the median over the log lines in the window [step - window, step] of the batch top-1
match, recon error (mm), L_kin, L_morph and the gradient norm, as a markdown table.

    python -m experiments.encoder_curves --run w10=experiments/results/encoder_weights/metrics_w10.jsonl \
        --run nokin=experiments/results/field_v2/encoder/metrics_pretrain_nokin.jsonl --step 5600 --step 11200
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

KEYS = ("top1", "recon_mm", "l_kin", "l_morph", "grad_norm")


def window_medians(path: str | Path, step: int, window: int = 1000) -> dict | None:
    """Median of each KEYS entry over the log lines with step in [step - window, step]; None when
    the run has no line there (it stopped earlier)."""
    rows = [json.loads(ln) for ln in Path(path).read_text().splitlines() if ln.startswith("{")]
    rows = [r for r in rows if "top1" in r and 0 <= step - r["step"] < window]
    if not rows:
        return None
    return {k: float(np.median([r[k] for r in rows])) for k in KEYS} | {"lines": len(rows)}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", action="append", required=True, metavar="NAME=METRICS_JSONL")
    ap.add_argument("--step", action="append", type=int, required=True)
    ap.add_argument("--window", type=int, default=1000)
    args = ap.parse_args(argv)
    print("| run | step | top-1 (batch) | recon (mm) | L_kin (m^2) | L_morph | grad norm | log lines |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for spec in args.run:
        name, sep, path = spec.rpartition("=")
        if not sep or not Path(path).is_file():
            raise SystemExit(f"--run {spec!r}: expected NAME=PATH to an existing metrics.jsonl")
        for s in args.step:
            m = window_medians(path, s, args.window)
            if m is None:
                print(f"| {name} | {s} | (stopped before) | | | | | |")
                continue
            print(f"| {name} | {s} | {m['top1']:.3f} | {m['recon_mm']:.1f} | {m['l_kin']:.3f} | "
                  f"{m['l_morph']:.0f} | {m['grad_norm']:.0f} | {m['lines']} |")


if __name__ == "__main__":
    main()
