"""CLI of the data stage: ``python -m mango_jax data {data,priors,baseline,report} ...``.

* ``data``: the training grasp set (:mod:`.grasps`): synthesise, judge and keep, resumable;
* ``priors``: contact priors of the seen hands from their grasps (:mod:`.priors`);
* ``baseline``: the synthesiser on the test splits, cached per object (:mod:`.baseline`);
* ``report``: the markdown report from the grasp set and the baseline cache (:mod:`.report`);
* ``robust-judge``: judge every stored grasp under the nominal test and the robust variants, one
  file per pair, resumable (:mod:`.robust`, training set v2);
* ``robust``: merge those labels into the grasp set (:mod:`.robust`).

Every output lies under ``--out`` (default ``runs/graspdata``) unless a flag names its own folder
(``make data`` and ``make baseline`` name the committed ones). Hyperparameters are config
overrides ``--config.KEY=VALUE`` of DataConfig / PriorConfig / BaselineConfig, checked before
anything is written. Overriding ``synth.n_iter`` without ``synth.decay_every`` sets the latter to
``n_iter // 100``, so the final annealing temperature does not depend on n_iter.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

from mango_jax import assets
from mango_jax import config as config_lib
from mango_jax.assets.fileio import OutputPathError, ensure_writable
from mango_jax.dataset.baseline import BaselineConfig, run_baseline
from mango_jax.dataset.grasps import (DEFAULT_ROOT, GRASPS_DIR, TEST_SPLITS, TRAIN_SPLIT, DataConfig,
                                      check_training_inputs, make_data, seen_hands)
from mango_jax.dataset.priors import PriorConfig, make_priors
from mango_jax.dataset.robust import (JUDGE_ORDER, aggregate_robust, judge_robust, judge_setting,
                                      merge_robust)
from mango_jax.dataset.report import write_report

CONFIGS = {"data": DataConfig, "priors": PriorConfig, "baseline": BaselineConfig}
# fields that must be > 0, checked before anything is written (a 0 batch fails deep in JAX)
POSITIVE = {
    "data": ("n_candidates", "max_rounds", "min_per_pair", "max_per_pair", "objects_per_call",
             "synth.n_iter", "synth.n_contacts", "synth.decay_every", "synth.step_size", "synth.grid_res", "synth.n_sdf_samples"),
    "priors": ("near_dist", "n_surface_points"),
    "baseline": ("n_per_object", "synth.n_iter", "synth.n_contacts", "synth.decay_every", "synth.step_size", "synth.grid_res", "synth.n_sdf_samples"),
}


def _config(cls, overrides: dict[str, str]):
    """``cls()`` with the overrides; a synth.n_iter override carries synth.decay_every along."""
    cfg = config_lib.apply_overrides(cls(), overrides)
    if "synth.n_iter" in overrides and "synth.decay_every" not in overrides:
        cfg = dataclasses.replace(cfg, synth=dataclasses.replace(
            cfg.synth, decay_every=max(1, cfg.synth.n_iter // 100)))
    config_lib.validate_positive(cfg, POSITIVE[next(k for k, c in CONFIGS.items() if c is cls)])
    return cfg


def _run_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--phase", default="all", choices=["all", "synth", "judge"],
                   help="synth: candidates only; judge: simulate and finalise existing candidates")
    p.add_argument("--backend", default="auto", choices=["auto", "mjx", "c"])
    p.add_argument("--nthread", type=int, default=None, help="MuJoCo C threads (default: all cores)")
    p.add_argument("--max-minutes", type=float, default=None,
                   help="start no new accelerator call after this long (the next run resumes)")


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m mango_jax data", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    root = dict(default=str(DEFAULT_ROOT), help=f"output root (default {DEFAULT_ROOT})")
    grasps_in = dict(default=str(GRASPS_DIR), help="grasp set read (default: the committed one)")
    d = sub.add_parser("data", help="synthesise and judge the training grasp set (resumable)")
    d.add_argument("--hands", nargs="*", default=None, help="default: the seen hands")
    d.add_argument("--objects", nargs="*", default=None, help=f"default: all of {TRAIN_SPLIT}")
    d.add_argument("--out", **root)
    d.add_argument("--grasps", default=None, help="grasp set written (default OUT/grasps)")
    d.add_argument("--candidates", default=None,
                   help="candidate files, the resume state (default OUT/candidates)")
    _run_flags(d)
    pr = sub.add_parser("priors", help="contact priors of the seen hands from their grasps")
    pr.add_argument("--hands", nargs="*", default=None)
    pr.add_argument("--out", **root)
    pr.add_argument("--grasps", **grasps_in)
    pr.add_argument("--priors", default=None,
                    help="writes PRIORS/<hand>/contact_prior.npy (default OUT/priors; the hands "
                         "folder to use them)")
    pr.add_argument("--figures", default=None, help="pictures of the priors (default OUT/figures)")
    b = sub.add_parser("baseline", help="the synthesiser on the test splits (resumable)")
    b.add_argument("--hands", nargs="*", default=None)
    b.add_argument("--splits", nargs="*", default=list(TEST_SPLITS))
    b.add_argument("--objects-limit", type=int, default=None, help="first N objects per split")
    b.add_argument("--objects-per-call", type=int, default=DataConfig.objects_per_call)
    b.add_argument("--out", **root)
    b.add_argument("--candidates", default=None,
                   help="candidate files (default OUT/candidates/baseline)")
    b.add_argument("--cache", default=None, help="per-object summaries (default OUT/baseline)")
    _run_flags(b)
    rj = sub.add_parser("robust-judge", help="judge the grasp set under the robust variants "
                        "(MuJoCo C, per pair, resumable)")
    rj.add_argument("--judged", required=True, help="pair files written (<judged>/<hand>/<object>.npz)")
    rj.add_argument("--hands", nargs="*", default=None, help="default: the seen hands")
    rj.add_argument("--objects", nargs="*", default=None, help="default: every pair of the hands")
    rj.add_argument("--grasps", **grasps_in)
    rj.add_argument("--out", **root)
    rj.add_argument("--variants", default=",".join(JUDGE_ORDER),
                    help="comma-separated, in the cascade's order (default: most selective first)")
    rj.add_argument("--per-pair", type=int, default=0, help="the first N grasps of a pair (0: all)")
    rj.add_argument("--no-cascade", action="store_true",
                    help="run every variant on every grasp (same labels; per-variant survivors "
                         "over all grasps, for attribution)")
    rj.add_argument("--nthread", type=int, default=None, help="MuJoCo C threads (default: all cores)")
    rj.add_argument("--no-progress", action="store_true")
    rb = sub.add_parser("robust", help="merge robust labels (data robust-judge) into the grasp set")
    rb.add_argument("--judged", required=True, help="the judge's pair files (<judged>/<hand>/<object>.npz)")
    rb.add_argument("--hands", nargs="*", default=None, help="default: the seen hands")
    rb.add_argument("--out", **root)
    rb.add_argument("--grasps", **grasps_in)
    rb.add_argument("--json", default=None, help="summary written here (per hand: pairs, n, robust, pairs below 80)")
    r = sub.add_parser("report", help="write the report from the grasp set and the baseline cache")
    r.add_argument("--out", **root)
    r.add_argument("--grasps", **grasps_in)
    r.add_argument("--cache", default=None, help="baseline summaries read (default OUT/baseline)")
    r.add_argument("--report", default=None, help="markdown file written (default OUT/graspdata.md)")
    return p


def _check_names(a) -> None:
    """Unknown hands and objects fail before any work (a misspelt object used to exit 0)."""
    from mango_jax.assets.resolve import check_object_names
    check_object_names(getattr(a, "objects", None) or [])
    hands = getattr(a, "hands", None)
    if hands and a.cmd in ("data", "priors"):
        check_training_inputs(hands, [])
    elif hands:
        known = set(assets.split_hands("seen")) | set(assets.split_hands("unseen"))
        bad = [h for h in hands if h not in known]
        if bad:
            raise ValueError(f"unknown hand(s) {bad}; known: {', '.join(sorted(known))}")


def _outputs(a, out: Path) -> list[tuple[Path, str, bool]]:
    """(path, what, is_dir) of every output of command ``a.cmd``."""
    if a.cmd == "data":
        return [(Path(a.grasps or out / "grasps"), "grasp set folder", True),
                (Path(a.candidates or out / "candidates"), "candidates folder", True)]
    if a.cmd == "priors":
        return [(Path(a.priors or out / "priors"), "priors folder", True),
                (Path(a.figures or out / "figures"), "figures folder", True)]
    if a.cmd == "baseline":
        return [(Path(a.cache or out / "baseline"), "baseline cache", True),
                (Path(a.candidates or out / "candidates" / "baseline"), "candidates folder", True)]
    if a.cmd == "robust-judge":
        return [(Path(a.judged), "robust-judge folder", True)]
    if a.cmd == "robust":
        return [(Path(a.grasps), "grasp set folder", True)] + (
            [(Path(a.json), "summary file", False)] if a.json else [])
    return [(Path(a.report or out / "graspdata.md"), "report file", False)]


def main(argv: list[str] | None = None) -> int:
    p = parser()
    a, rest = p.parse_known_args(argv)
    try:
        overrides = config_lib.parse_cli_overrides(rest)
        if overrides and a.cmd not in CONFIGS:
            raise ValueError(f"{a.cmd} takes no --config overrides")
        cfg = _config(CONFIGS[a.cmd], overrides) if a.cmd in CONFIGS else None
    except ValueError as e:
        p.error(str(e))
    out = Path(a.out)
    try:
        _check_names(a)
        for path, what, is_dir in _outputs(a, out):
            ensure_writable(path, what, is_dir)
        if cfg is not None:
            print("config:", json.dumps(config_lib.config_to_dict(cfg)), flush=True)
        if a.cmd == "data":
            make_data(a.hands, a.objects, cfg, Path(a.grasps or out / "grasps"), a.backend,
                      a.max_minutes, Path(a.candidates or out / "candidates"), a.phase, a.nthread)
        elif a.cmd == "priors":
            make_priors(a.hands, cfg, Path(a.grasps), Path(a.priors or out / "priors"),
                        Path(a.figures or out / "figures"))
        elif a.cmd == "baseline":
            run_baseline(a.hands, tuple(a.splits), cfg, a.backend, a.max_minutes,
                         Path(a.cache or out / "baseline"), a.objects_limit,
                         Path(a.candidates or out / "candidates" / "baseline"), a.objects_per_call,
                         a.nthread, a.phase)
        elif a.cmd == "robust-judge":
            from mango_jax.sim import variants as variants_lib
            variants = variants_lib.by_name(a.variants)
            sig = judge_setting(variants, a.per_pair, not a.no_cascade)
            hands = a.hands or seen_hands()
            judge_robust(Path(a.grasps), Path(a.judged), hands, a.objects, variants, a.per_pair,
                         not a.no_cascade, a.nthread, progress=not a.no_progress)
            for h, acc in aggregate_robust(Path(a.judged), hands, variants, sig).items():
                print(h, json.dumps({k: acc[k] for k in ("pairs", "n", "nominal", "robust")}), flush=True)
        elif a.cmd == "robust":
            summary = merge_robust(Path(a.judged), Path(a.grasps), a.hands or seen_hands())
            text = json.dumps(summary, indent=1)
            print(text)
            if a.json:
                from mango_jax.assets.fileio import atomic_write
                atomic_write(a.json, text)
        else:
            print(write_report(Path(a.report or out / "graspdata.md"), Path(a.grasps),
                               Path(a.cache or out / "baseline")))
    except (ValueError, KeyError, OSError) as e:       # FileNotFoundError is an OSError
        # a KeyError's str() is its quoted key: show its message instead
        print(f"error: {e.args[0] if isinstance(e, KeyError) and e.args else e}", file=sys.stderr)
        return 2
    return 0
