#!/usr/bin/env bash
# Run: run(command="WEIGHTS='10 100' ENC_TL=200 bash experiments/device/encoder_weights.sh", carry=[".whl_slim"])
# One device call: the robot encoder (contact priors) trained concurrently at each L_kin weight in
# WEIGHTS for ENC_TL s each, then evaluated (top-1 match, mean rank, recon error and the
# grad-norm ratio L_morph / (w L_kin) at the run's own weight). Two runs at 200 s reach about the
# steps of the v2 pair of 2026-12-21 (same card, also two at a time), so the rows compare with it.
# Returns pretrain_eval.json, encoder_weights.json (a results record), robot_encoder_w<W>.msgpack
# and logs.tgz (each run's metrics.jsonl).
set -uo pipefail
source experiments/device/setup.sh
WEIGHTS=${WEIGHTS:-10 100}; ENC_TL=${ENC_TL:-200}
L=/tmp/logs; mkdir -p $L; trap 'tar czf $OUT/logs.tgz -C /tmp logs' EXIT
t0=$(date +%s)
for w in $WEIGHTS; do
  XLA_PYTHON_CLIENT_MEM_FRACTION=0.3 python3 -m mango_jax pretrain train --workdir runs/pretrain_w$w --no-progress \
    --config.kin_weight=$w --config.time_limit_s=$ENC_TL > $L/train_w$w.log 2>&1 &
done
wait
echo "encoder train wall $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
WD=""; for w in $WEIGHTS; do WD="$WD --workdir runs/pretrain_w$w"; tail -n 1 runs/pretrain_w$w/metrics.jsonl | cut -c1-300; done
python3 -m mango_jax pretrain evaluate $WD --out $OUT/pretrain_eval.json --record $OUT/encoder_weights.json 2>&1 | grep -v Warn | tee $L/eval.log
for w in $WEIGHTS; do
  python3 -m mango_jax pretrain export --workdir runs/pretrain_w$w --out $OUT/robot_encoder_w$w.msgpack
  cp runs/pretrain_w$w/metrics.jsonl $L/metrics_w$w.jsonl
done
echo "call wall $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
