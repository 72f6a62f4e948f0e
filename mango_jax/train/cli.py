"""CLIs of the training stages: ``python -m mango_jax pretrain ...`` (the robot encoder,
:mod:`.pretrain`) and ``python -m mango_jax train ...`` (the interaction-field model, :mod:`.field`).

Config overrides are ``--config.KEY=VALUE`` (:mod:`mango_jax.config`), checked before any file
is written; run directories default to ``runs/<stage>``.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import jax

from mango_jax import config as config_lib
from mango_jax import hands
from mango_jax.assets.fileio import atomic_write, ensure_writable
from mango_jax.train import field as F
from mango_jax.train import pretrain as P


def pretrain_main(argv: list[str] | None = None) -> int:
    """``python -m mango_jax pretrain {train,evaluate,export}``: the robot encoder."""
    argv = list(sys.argv[1:] if argv is None else argv)
    command = "python -m mango_jax pretrain " + " ".join(argv)
    cmd = argv.pop(0) if argv and argv[0] in ("train", "evaluate", "export") else "train"
    p = argparse.ArgumentParser(
        prog=f"python -m mango_jax pretrain {cmd}",
        description="Pretrain / evaluate / export the morpho-kinematic robot encoder. "
                    "Config overrides: --config.KEY=VALUE (e.g. --config.steps=1000, "
                    "--config.no_kin=true, --config.encoder.k=16).")
    p.add_argument("--workdir", action="append", default=None,
                   help="run directory (checkpoints, config.json); evaluate accepts several")
    p.add_argument("--out", default=None, help="export: output file; evaluate: JSON file")
    p.add_argument("--pairs", type=int, default=None, help="evaluate: pairs per hand")
    p.add_argument("--pair-max-angle", type=float, default=0.0,
                   help="evaluate: 0 = independent configuration pairs (default protocol); "
                        "> 0 = q2's wrist within this angle (rad) of q1's")
    p.add_argument("--record", default=None, help="evaluate: also write a results record here")
    p.add_argument("--release", action="append", default=None,
                   help="evaluate: a release file (robot_encoder.msgpack) instead of a workdir")
    p.add_argument("--hands", default=None,
                   help="evaluate: comma-separated converted hands, names or folders, in the split "
                        "file or not (default: the benchmark's seen + unseen hands)")
    p.add_argument("--no-progress", action="store_true")
    args, rest = p.parse_known_args(argv)
    try:
        overrides = config_lib.parse_cli_overrides(rest)
    except ValueError as e:
        p.error(str(e))
    workdirs = args.workdir or ["runs/pretrain"]
    try:
        if cmd == "train":
            if len(workdirs) != 1:
                p.error("train takes one --workdir")
            cfg = P.validate(config_lib.apply_overrides(P.PretrainConfig(), overrides))
            ensure_writable(workdirs[0], "pretrain workdir")
            print(json.dumps(config_lib.config_to_dict(cfg)), flush=True)
            summary = P.train(cfg, workdirs[0], progress=not args.no_progress)
            print(json.dumps(summary), flush=True)
        elif cmd == "evaluate":
            for path, what in ((args.out, "--out JSON file"), (args.record, "--record file")):
                if path:
                    ensure_writable(path, what, is_dir=False)
            hand_names = [h.strip() for h in (args.hands or "").split(",") if h.strip()] or None
            for h in hand_names or ():
                hands.load_hand(h)          # an unknown hand fails before any encoder runs
            results = {}
            runs = [("release", r) for r in args.release or []] + \
                [("workdir", w) for w in (args.workdir or ([] if args.release else workdirs))]
            for kind, src in runs:
                if kind == "release":
                    cfg, params = P.load_release(src)
                    step = "release"
                else:
                    cfg, params, step = P.load_checkpoint(src)
                cfg = config_lib.apply_overrides(cfg, overrides)
                res = P.evaluate(params, cfg, hand_names, n_pairs=args.pairs,
                                 pair_max_angle=args.pair_max_angle)
                name = f"{Path(src).name} (step {step}{', no_kin' if cfg.no_kin else ''})"
                results[name] = res
                tag = "" if args.pair_max_angle == 0 else f"_pair{args.pair_max_angle:g}"
                if kind == "workdir":
                    atomic_write(Path(src) / f"eval{tag}.json", json.dumps(res, indent=1) + "\n")
            print(P.format_table(results), flush=True)
            if args.out:
                atomic_write(Path(args.out), json.dumps(results, indent=1) + "\n")
            if args.record:
                P.write_eval_record(results, args.record, command,
                                  jax.devices()[0].device_kind)
        else:
            if not args.out:
                p.error("export needs --out FILE")
            print(P.export_release(workdirs[0], ensure_writable(args.out, "release file", is_dir=False)))
    except (ValueError, FileNotFoundError, hands.HandError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


def field_main(argv: list[str] | None = None) -> int:
    """``python -m mango_jax train {fit,evaluate,export}``: the interaction-field model."""
    argv = list(sys.argv[1:] if argv is None else argv)
    cmd = argv.pop(0) if argv and argv[0] in ("fit", "export", "evaluate") else "fit"
    p = argparse.ArgumentParser(prog=f"python -m mango_jax train {cmd}",
                                description="Train / evaluate / export the interaction-field model. "
                                "Config overrides: --config.KEY=VALUE (e.g. --config.epochs=10, "
                                "--config.fields=euclidean, --config.data.objects=pointcloud, "
                                "--config.encoder=nokin, --config.net.d=64).")
    p.add_argument("--workdir", default="runs/field")
    p.add_argument("--out", default=None,
                   help="export: release file (default <workdir>/field_model.msgpack)")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--distributed", action="store_true",
                   help="fit: one of several processes (jax.distributed; every process runs the same "
                        "command on a shared workdir); the cluster's environment or the next three "
                        "flags say where the others are")
    p.add_argument("--coordinator", default=None, help="with --distributed: HOST:PORT of process 0")
    p.add_argument("--num-processes", type=int, default=None)
    p.add_argument("--process-id", type=int, default=None)
    args, rest = p.parse_known_args(argv)
    try:
        if args.distributed or args.coordinator:
            if cmd != "fit":
                raise ValueError(f"--distributed is for fit; {cmd} runs in one process")
            from mango_jax.train.runs import init_distributed
            init_distributed(args.coordinator, args.num_processes, args.process_id)
        overrides = config_lib.parse_cli_overrides(rest)
        if cmd == "fit":
            cfg = F.validate(config_lib.apply_overrides(F.FieldTrainConfig(), overrides))
            ensure_writable(args.workdir, "train workdir")
            print(json.dumps(config_lib.config_to_dict(cfg)), flush=True)
            print(json.dumps(F.train(cfg, args.workdir, progress=not args.no_progress)), flush=True)
        elif cmd == "evaluate":
            cfg, params, step, data = F.load_checkpoint(args.workdir)
            cfg = config_lib.apply_overrides(cfg, overrides)
            res = F.evaluate(params, data, cfg)
            atomic_write(Path(args.workdir) / "eval.json", json.dumps(res, indent=1) + "\n")
            print(json.dumps(res, indent=1))
        else:
            out = ensure_writable(args.out or Path(args.workdir) / "field_model.msgpack", "release file",
                                  is_dir=False)
            print(F.export_release(args.workdir, out))
    except (ValueError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0
