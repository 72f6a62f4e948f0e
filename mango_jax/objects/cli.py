"""CLI: ``python -m mango_jax objects {decompose,fidelity}``.

* ``decompose [--all | NAME ...] [--out DIR] [--decompositions default,fine]``: precompute convex
  decompositions (cached; ``fine`` is the robust test's 16-hull variant);
* ``fidelity [--all | NAME ...] --json OUT.json --markdown OUT.md [--decompositions default,fine]
  [--modes hulls,primitives] [--skip-uncached] [--config.KEY=VALUE ...]`` (or ``--from-json
  F.json --markdown OUT.md``: the report again from an earlier run's JSON): distance from each
  mesh surface to its collision surface and the volume difference (:mod:`.fidelity`), for the
  decomposition's hulls and with primitive substitution. Overrides are keys of
  ``FidelityRunConfig`` (``fidelity.n_surface``, ``primitives.tolerance``, ``decomposition.*``,
  the last applied to every decomposition measured).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import shlex
import sys
from pathlib import Path

from mango_jax import assets
from mango_jax import config as config_lib
from mango_jax.assets.fileio import OutputPathError, atomic_write, ensure_writable
from mango_jax.objects.decompose import DecompositionConfig, cache_dirs, decompose_all


def _decompositions(labels: str, base: DecompositionConfig) -> dict[str, DecompositionConfig]:
    """'default,fine' -> label -> config (fine: the robust test's 16-hull variant), each with the
    fields that ``base`` overrides from the default applied on top."""
    from mango_jax.sim.variants import FINE_DECOMPOSITION

    presets = {"default": DecompositionConfig(), "fine": FINE_DECOMPOSITION}
    changed = {f.name: getattr(base, f.name) for f in dataclasses.fields(base)
               if getattr(base, f.name) != getattr(DecompositionConfig(), f.name)}
    out = {}
    for label in (x for x in labels.split(",") if x):
        if label not in presets:
            raise ValueError(f"unknown decomposition {label!r}; valid: {sorted(presets)}")
        out[label] = dataclasses.replace(presets[label], **changed)
    if not out:
        raise ValueError("--decompositions names none; valid: default, fine")
    return out


def _check_names(names: list[str]) -> None:
    """Unknown benchmark names and missing mesh files fail before any work."""
    from mango_jax.assets.resolve import check_object_names

    paths = [n for n in names if Path(n).suffix.lower() in (".ply", ".stl", ".obj")]
    check_object_names([n for n in names if n not in paths])
    missing = [n for n in paths if not Path(n).expanduser().is_file()]
    if missing:
        raise FileNotFoundError(f"object mesh(es) {missing} do not exist; pass PLY/STL/OBJ files")


def _fidelity(args, rest) -> int:
    from mango_jax.eval.records import git_commit
    from mango_jax.objects import fidelity_report as R

    if args.from_json:                      # the report again from an earlier run's records
        ensure_writable(args.markdown, "fidelity report", is_dir=False)
        atomic_write(args.markdown, R.markdown(json.loads(Path(args.from_json).read_text())))
        return 0

    cfg = config_lib.apply_overrides(R.FidelityRunConfig(), config_lib.parse_cli_overrides(rest))
    cfg.primitives.validate()
    config_lib.validate_positive(cfg, ("fidelity.n_surface", "fidelity.n_volume"))
    decomps = _decompositions(args.decompositions, cfg.decomposition)
    modes = tuple(m for m in args.modes.split(",") if m)
    if not modes or set(modes) - set(R.MODES):
        raise ValueError(f"--modes {args.modes!r}; valid: {','.join(R.MODES)}")
    names = assets.all_objects() if args.all else args.names
    _check_names(names)
    ensure_writable(args.json, "fidelity JSON", is_dir=False)
    ensure_writable(args.markdown, "fidelity report", is_dir=False)
    commit = git_commit()          # the code that runs, before any output appears
    doc = R.run(names, decomps, modes, cfg, skip_uncached=args.skip_uncached)
    doc.update(commit=commit, machine=args.machine,
               command="python -m mango_jax objects fidelity " + shlex.join(args.argv))
    atomic_write(args.json, json.dumps(doc, indent=1) + "\n")
    atomic_write(args.markdown, R.markdown(doc))
    for r in doc["runs"]:
        print(json.dumps({"decomposition": r["decomposition"], "mode": r["mode"],
                          **{k: v for k, v in r["summary"].items() if k != "failing"}}), flush=True)
        for e in r["errors"]:
            print(f"error: {r['decomposition']} {r['mode']} {e['name']}: {e['error']}", file=sys.stderr)
    return 1 if any(r["errors"] for r in doc["runs"]) else 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    p = argparse.ArgumentParser(prog="python -m mango_jax objects", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("decompose", help="precompute convex decompositions (cached)")
    d.add_argument("names", nargs="*", help="benchmark names (dataset+name) or mesh paths")
    d.add_argument("--all", action="store_true", help="all benchmark objects")
    d.add_argument("--out", type=Path, default=None,
                   help="output dir (default: the user cache; mango_jax/data/convex to commit)")
    d.add_argument("--decompositions", default="default",
                   help="comma-separated: default (8 hulls), fine (16 hulls, the robust variant)")
    f = sub.add_parser("fidelity", help="mesh surface -> collision surface distance, volume",
                       description="Config overrides: --config.KEY=VALUE (e.g. "
                                   "--config.primitives.tolerance=0.0005, --config.fidelity.n_surface=5000).")
    f.add_argument("names", nargs="*", help="benchmark names (dataset+name) or mesh paths")
    f.add_argument("--all", action="store_true", help="all benchmark objects")
    f.add_argument("--json", type=Path, default=None, help="output JSON (every record)")
    f.add_argument("--from-json", type=Path, default=None,
                   help="only rewrite --markdown from this earlier output JSON (no measuring)")
    f.add_argument("--markdown", type=Path, required=True, help="output markdown report")
    f.add_argument("--decompositions", default="default",
                   help="comma-separated: default (8 hulls), fine (16 hulls, the robust variant)")
    f.add_argument("--modes", default="hulls,primitives", help="comma-separated: hulls,primitives")
    f.add_argument("--skip-uncached", action="store_true",
                   help="skip objects whose decomposition is not cached (instead of running CoACD)")
    f.add_argument("--machine", default="unknown", help="the machine that ran it, for the report")
    args, rest = p.parse_known_args(argv)
    if args.cmd == "decompose" and rest:
        p.error(f"unrecognized arguments: {' '.join(rest)}")
    if getattr(args, "all", False) and args.names:
        p.error("pass names or --all, not both")
    if args.cmd == "fidelity" and args.from_json:
        if args.names or args.all or args.json:
            p.error("--from-json rewrites the report only: pass no names, --all or --json")
    elif not (args.all or args.names):
        p.error("name objects or pass --all")
    elif args.cmd == "fidelity" and args.json is None:
        p.error("--json OUT.json is required")
    logging.basicConfig(level=logging.WARNING)
    args.argv = argv[1:]
    try:
        if args.cmd == "fidelity":
            return _fidelity(args, rest)
        decomps = _decompositions(args.decompositions, DecompositionConfig())
        out = args.out or cache_dirs()[1]
        ensure_writable(out, "decomposition folder")
        for label, cfg in decomps.items():
            for r in decompose_all(args.names if not args.all else assets.all_objects(), out, cfg):
                print(json.dumps({"decomposition": label, **r}), flush=True)
    except (OutputPathError, ValueError, KeyError, FileNotFoundError) as e:
        print(f"error: {e.args[0] if isinstance(e, KeyError) and e.args else e}", file=sys.stderr)
        return 2
    return 0
