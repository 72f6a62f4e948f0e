#!/usr/bin/env bash
# The field release at the paper's full schedule (150 epochs), trained across device calls. Run the
# same command every call, each within the machine's idle window after the last:
#   run(command="ENCODER=1 END=580 bash experiments/device/field_long.sh", carry=[".whl_slim"])   # first
#   run(command="END=580 bash experiments/device/field_long.sh", carry=[".whl_slim"])             # next
# TRAIN_ARGS: extra trainer overrides (e.g. "--config.data.sigma_floor=0.002"); pass the same on every
# call, since a resumed run must match its saved config (train.check_resumable refuses otherwise).
# First call (ENCODER=1): the robot encoder v2 pair (encoders.sh), then the field model with the new
# encoder starts in a detached process (it outlives the call while the machine stays held). Every
# call waits until END s, then returns the metrics, a release exported from the latest checkpoint
# and that checkpoint (field_ckpt.tgz.*). Once training has ended and >= 150 s are left, the
# synthesis speed of the new release is measured. To go on on a fresh machine, stage the run in the
# repository (experiments/results/field_v2: the returned field_ckpt.tgz.* and the encoder it trains
# with, robot_encoder.msgpack, committed until the finished release replaces the package's): it
# resumes from there. `FIELD=1 bash experiments/device/aside.sh out` keeps the staged run in and
# moves the package's field release and nokin encoders out, so the call fits.
# SIDE="command" (carry .devassets too): a job that shares the machine with the training (e.g. the
# MJX-C pool agreement), started detached once in /tmp/side, its working directory, returned as
# side.tgz by every call; it resumes on a fresh machine from the files that came back, if its
# command reads them (write them under /tmp/side). It is not free: the MJX pool beside a 10-epoch
# field training on an H200 (2026-12-24) slowed it from 57 to 35 steps/s.
set -uo pipefail
t0=$(date +%s); END=${END:-580}
source experiments/device/setup.sh   # wheels, paths, assets (when carried), device.txt
WD=/tmp/runs/field; ENC=/tmp/enc_v2; L=/tmp/logs; mkdir -p $L /tmp/runs
STAGE=experiments/results/field_v2
trap 'tar czf $OUT/logs.tgz -C /tmp logs' EXIT
# Side job: started first, once per machine, detached (it outlives the call while the machine is
# held). GPU memory shares: side 0.2, PRE 0.5, encoders 0.3 each, field 0.6 (PRE, encoders and
# field run one after another).
if [ -n "${SIDE:-}" ] && ! pgrep -f "side_job" > /dev/null && [ ! -f /tmp/side/done ]; then
  mkdir -p /tmp/side; echo "side: starting at $(( $(date +%s) - t0 )) s: $SIDE" | tee -a $OUT/device.txt
  XLA_PYTHON_CLIENT_MEM_FRACTION=0.2 setsid nohup \
    bash -c "exec -a side_job bash -c '$SIDE && touch /tmp/side/done'" > /tmp/side/side.log 2>&1 < /dev/null &
fi
trap 'tar czf $OUT/logs.tgz -C /tmp logs; [ -d /tmp/side ] && tar czf $OUT/side.tgz -C /tmp side' EXIT

# PRE="command": run first, once per machine, within END (e.g. a short benchmark).
if [ -n "${PRE:-}" ] && [ ! -f /tmp/pre_done ]; then
  XLA_PYTHON_CLIENT_MEM_FRACTION=0.5 timeout 150 bash -c "$PRE" > $L/pre.log 2>&1; echo "pre rc $? at $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
  grep -v Warn $L/pre.log | tail -4; touch /tmp/pre_done
fi
running() { pgrep -f "mango_jax train --workdir $WD" > /dev/null; }
left() { echo $(( END - ($(date +%s) - t0) )); }

# 1. Encoder v2 (first call). The working tree is copied afresh every call, so the v2 files are kept
# in $ENC and put into the package before anything reads the encoder (training, export, bench).
if [ "${ENCODER:-0}" = 1 ] && [ ! -f $ENC/robot_encoder.msgpack ]; then
  ENC_TL=${ENC_TL:-200} source experiments/device/encoders.sh
  mkdir -p $ENC && cp $OUT/robot_encoder.msgpack $OUT/robot_encoder_nokin.msgpack $ENC/
  mv $OUT/pretrain_eval.json $OUT/encoder_v2.json $L/ 2>/dev/null   # in logs.tgz: 8 files come back at most
elif [ ! -f $ENC/robot_encoder.msgpack ] && [ -f $STAGE/robot_encoder.msgpack ]; then
  mkdir -p $ENC && cp $STAGE/robot_encoder*.msgpack $ENC/      # the staged run's encoder
fi
[ -f $ENC/robot_encoder.msgpack ] && cp $ENC/*.msgpack mango_jax/data/
sha256sum mango_jax/data/robot_encoder.msgpack | tee -a $OUT/device.txt

# 2. The field model: start (or resume from a carried checkpoint) unless it runs or has ended.
if [ ! -d $WD/checkpoints ] && ls $STAGE/field_ckpt.tgz.* > /dev/null 2>&1; then
  mkdir -p $WD && cat $STAGE/field_ckpt.tgz.* | tar xz -C $WD && echo "field: staged checkpoint $(ls $WD/checkpoints)" | tee -a $OUT/device.txt
fi
if ! running && [ ! -f $WD/done ]; then
  echo "field: starting at $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
  XLA_PYTHON_CLIENT_MEM_FRACTION=0.6 setsid nohup python3 -m mango_jax train --workdir $WD --no-progress \
    --config.epochs=150 --config.eval_every=6000 --config.ckpt_every=2000 ${TRAIN_ARGS:-} > $WD.log 2>&1 < /dev/null &
  sleep 5
fi
while running && [ $(left) -gt 45 ]; do
  sleep 20; tail -1 $WD/metrics.jsonl 2>/dev/null | cut -c1-240
done
# ended = the run's summary line says it stopped at its last step (not by a limit or a crash)
running || { grep '"total_steps"' $WD.log | grep -q '"stopped": null' && touch $WD/done; }
tail -3 $WD.log | cut -c1-800
cp $WD/metrics.jsonl $WD/config.json $L/ 2>/dev/null; cp $WD.log $L/field_train.log

# 3. Return the latest finished checkpoint (split under the 16 MiB a file may have) and a release.
S=$(ls $WD/checkpoints 2>/dev/null | grep -E '^[0-9]+$' | sort -n | tail -1)
if [ -n "$S" ]; then
  tar czf /tmp/field_ckpt.tgz -C $WD config.json metrics.jsonl checkpoints/$S
  split -b 12m -d /tmp/field_ckpt.tgz $OUT/field_ckpt.tgz.
  XLA_PYTHON_CLIENT_MEM_FRACTION=0.1 python3 -m mango_jax train export --workdir $WD --out $OUT/field_model.msgpack 2>&1 | tail -1
  echo "checkpoint step $S returned at $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
fi

# 4. Training over and time left: synthesis speed of the new release (issue 19 item 5).
if [ -f $WD/done ] && [ -f $OUT/field_model.msgpack ] && [ $(left) -gt 150 ]; then
  cp $OUT/field_model.msgpack mango_jax/data/field_model.msgpack
  timeout $(( $(left) - 15 )) python3 experiments/bench_realise.py --hands ${HANDS:-barrett,allegro} \
    --batches ${BATCHES:-1000,100} --out $L/bench_realise.json 2>&1 | grep -v Warn | tail -20
fi
echo "call wall $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
