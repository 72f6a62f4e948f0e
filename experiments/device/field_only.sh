#!/usr/bin/env bash
# One short device call: the field model with the committed encoder release, sized by a short
# timing run so that training ends by END s; returns the release, metrics and logs.
set -uo pipefail
source experiments/device/setup.sh   # wheels, paths, assets (when carried), device.txt
END=${END:-450}
L=/tmp/logs; mkdir -p $L; trap 'tar czf $OUT/logs.tgz -C /tmp logs' EXIT
t0=$(date +%s)
python3 -m mango_jax train --workdir /tmp/runs/ftime --no-progress --config.epochs=0.1 \
  --config.log_every=20 --config.eval_every=100000 --config.val_max=24 > $L/field_timing.log 2>&1
# The best logged window of metrics.jsonl (the first includes compilation, the summary the eval).
SPS=$(python3 -c "import json,sys; print(max(json.loads(l).get('steps_per_s', 0) for l in open(sys.argv[1]) if l.startswith('{')))" /tmp/runs/ftime/metrics.jsonl)
SPS=${SPS:-40}
FIELD_S=$(( END - ($(date +%s) - t0) - 30 ))
EPOCHS=$(python3 -c "print(round(min(150.0, $SPS * ($FIELD_S - 35) * 24 / 18935), 2))")
EVAL=$(python3 -c "print(max(300, int($EPOCHS * 18935 / 24 / 6)))")
echo "field timing $SPS steps/s at $(( $(date +%s) - t0 )) s -> FIELD_S $FIELD_S epochs $EPOCHS" | tee -a $OUT/device.txt
WD=/tmp/runs/field; mkdir -p /tmp/runs
python3 -m mango_jax train --workdir $WD --no-progress --config.epochs=$EPOCHS --config.eval_every=$EVAL \
  --config.ckpt_every=$EVAL --config.time_limit_s=$FIELD_S > $WD.log 2>&1
tail -2 $WD.log | cut -c1-800
cp $WD/metrics.jsonl $L/field_metrics.jsonl; cp $WD.log $L/field_train.log; cp $WD/config.json $L/field_config.json
python3 -m mango_jax train export --workdir $WD --out $OUT/field_model.msgpack 2>&1 | tail -2
echo "call wall $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
