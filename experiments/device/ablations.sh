#!/usr/bin/env bash
# Run: run(command="VARIANTS=nokin,euclidean bash experiments/device/ablations.sh", carry=[".whl_slim", ".devassets"])
# after `bash experiments/device/slim_wheels.sh` and `bash experiments/device/assets_pack.sh` here
# (the G variants also need experiments/device/ablation_gaussians.sh's fits in the tree first).
# Table II in one device call: `python -m mango_jax ablations run --out runs/ablations` for the
# VARIANTS (comma-separated, registry order; empty = all) until END s: each variant is trained with
# the Table I release's schedule and seeds (resumed from its checkpoint where one is there),
# exported, then judged with the Table I protocol (C on the host's cores and MJX). ABL_ARGS: extra
# arguments of the run (e.g. --phase train: every release first; --config.eval.seeds=0 on a first
# pass, seeds added later keep the results; --config.* only on a new runs/ablations).
# Returns (at most 8 files):
#   ablations.tgz        runs/ablations without checkpoints and releases (configs, metrics, training
#                        rows, eval results, table2.md): here `tar xzf ablations.tgz -C runs`
#   release_<v>.msgpack  releases whose evaluation is not finished (RELEASES=1, exactly "1": every
#                        selected variant's; at most MAXREL, default 3, and at most 5 less the
#                        checkpoint's parts): runs/ablations/<v>/release.msgpack
#   ckpt_<v>.tgz.part*   the latest checkpoint of a training that did not finish:
#                        `cat ckpt_<v>.tgz.part* | tar xz -C runs/ablations/<v>/train`
#   device.txt, logs.tgz
# Resumable: on the same warm machine runs/ablations is still there; on a fresh one carry what a
# variant in progress needs (runs/ablations/config.json and runs/ablations/<v>; a checkpoint is
# ~16 MB, a release 5.5 MB, so mind the 64 MiB a call takes). ORACLE=1 adds each variant's
# realisation oracle (experiments/realise_oracle.py --variant) after the run.
set -uo pipefail
source experiments/device/setup.sh   # wheels, paths, assets (when carried), device.txt
END=${END:-560}; VARIANTS=${VARIANTS:-}; A=runs/ablations
# E10=1: the committed 10-epoch Table II's settings (experiments/results/ablations_e10: cmap.test,
# seed 0, synthesis only; judged on a CPU with `ablations run --phase eval --config.eval.backends=c`)
[ "${E10:-0}" = 1 ] && ABL_ARGS="--config.train.epochs=10 --config.train.eval_every=1000 --config.eval.splits=cmap.test --config.eval.seeds=0 --config.eval.backends= ${ABL_ARGS:-}"
t0=$(date +%s)
L=/tmp/logs; mkdir -p $L $A
finish() {
  cp $A/table2.md $L/ 2>/dev/null
  tar czf $OUT/ablations.tgz --exclude=checkpoints --exclude=checkpoints.damaged --exclude='*.msgpack' -C runs ablations
  # releases still needed by an unfinished evaluation, then an unfinished training's checkpoint
  python3 - $A "$VARIANTS" "${RELEASES:-0}" > /tmp/abl_state.txt <<'P'
import sys
from pathlib import Path
from mango_jax.eval import ablations as A, table1, table2 as T2
out = Path(sys.argv[1])
if (out / "config.json").is_file():
    cfg = T2.resolve_config(out)
    for v in A.select(sys.argv[2]):
        d, rel = out / v.name, T2.release_path(out, v.name)
        if rel.is_file() and (sys.argv[3] == "1" or table1.missing_jobs(A.eval_config(v, cfg.eval, rel), d / "eval")):
            print("release", v.name)
        elif not rel.is_file() and (d / "train" / "checkpoints").is_dir():
            print("ckpt", v.name)
P
  # the device returns 8 files: ablations.tgz, logs.tgz, device.txt, the checkpoint's parts, then
  # releases in what is left (at most MAXREL)
  read -r kind v < <(grep '^ckpt ' /tmp/abl_state.txt)
  if [ -n "${v:-}" ]; then
    last=$(ls $A/$v/train/checkpoints | grep -E '^[0-9]+$' | sort -n | tail -1)
    tar czf - -C $A/$v/train checkpoints/$last | split -b 15M - $OUT/ckpt_$v.tgz.part
  fi
  room=$(( 5 - $(ls $OUT | grep -c '\.tgz\.part') )); max=${MAXREL:-3}
  [[ "$max" =~ ^[0-9]+$ ]] || { echo "MAXREL=$max is not a number; using 3"; max=3; }
  [ $max -lt $room ] || max=$room
  n=0
  while read -r kind v; do
    if [ $n -lt $max ]; then cp $A/$v/release.msgpack $OUT/release_$v.msgpack; n=$((n + 1)); fi
  done < <(grep '^release ' /tmp/abl_state.txt)
  tar czf $OUT/logs.tgz -C /tmp logs
  echo "call wall $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
}
trap finish EXIT
# The run stops starting work at its deadline (training ends with a checkpoint, the export and
# the table still fit); SIGINT is the fallback: a training saves a checkpoint, results are atomic.
ORACLE_S=${ORACLE_S:-$([ "${ORACLE:-0}" = 1 ] && echo 150 || echo 0)}   # kept for the oracles
LEFT=$(( END - ($(date +%s) - t0) - 50 - ORACLE_S ))
[ $LEFT -gt 60 ] || LEFT=60     # --deadline-s 0 would mean none
timeout -s INT -k 20 $(( LEFT + 30 )) python3 -m mango_jax ablations run --out $A --variants "$VARIANTS" \
  --deadline-s $LEFT --no-progress ${ABL_ARGS:-} > $L/run.log 2>&1
echo "ablations run rc $? after $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
grep -E '^(ablations:|train:|step |\{)' $L/run.log | cut -c1-400 | tail -n 30
# ORACLE=1: each variant's realisation ceiling (M* of its primitives and field, validation grasps,
# the start facing the grasp that the field model's samples pair with, C judge) where it has none
# yet, in what is left of the call (python -m mango_jax ablations table shows it beside the success
# rates).
if [ "${ORACLE:-0}" = 1 ]; then
  for v in $(python3 -c "from mango_jax.eval import ablations as A; print(' '.join(v.name for v in A.select('$VARIANTS')))"); do
    rem=$(( END - ($(date +%s) - t0) - 40 )); [ $rem -gt 60 ] || break
    [ -f $A/$v/oracle.json ] && continue
    mkdir -p $A/$v
    timeout $rem python3 experiments/realise_oracle.py --variant $v --n ${ORACLE_N:-48} --q0 near --out $A/$v/oracle.json \
      > $L/oracle_$v.log 2>&1; echo "oracle $v rc $? at $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
  done
fi
python3 -m mango_jax ablations table --out $A > $L/table.log 2>&1 || tail -n 5 $L/table.log
grep -v Warn $L/table.log | head -n 30
