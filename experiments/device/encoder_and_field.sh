#!/usr/bin/env bash
# Run: run(command="FIELD_S=auto bash experiments/device/encoder_and_field.sh", carry=[".whl_slim"])
# after `bash experiments/device/slim_wheels.sh` here.
# One device call: (1, with ENCODER=1) robot encoder v2 with and without L_kin, trained concurrently, evaluated,
# exported (to $OUT and into the package on the device); (2) the field model, trained with the new
# encoder in a detached process for FIELD_S seconds (epochs = min(150, what a timing run says fits),
# so the cosine schedule ends with the run). Follow with `WAIT=560 bash experiments/device/field_train.sh`.
set -uo pipefail
python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target /tmp/site .whl_slim/*.whl || exit 1
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
export JAX_COMPILATION_CACHE_DIR=/tmp/jaxcache
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader | tee $OUT/device.txt
git rev-parse HEAD >> $OUT/device.txt 2>/dev/null; git status --short mango_jax >> $OUT/device.txt
L=/tmp/logs; mkdir -p $L; trap 'tar czf $OUT/logs.tgz -C /tmp logs' EXIT
t0=$(date +%s)
# ENCODER=0 (default): skip the encoder and train the field model with the committed encoder, ending
# and exported inside this call (a release even if no second call gets a machine). ENCODER=1: both.
ENCODER=${ENCODER:-0}
if [ "$ENCODER" = 1 ]; then
ENC_TL=${ENC_TL:-330} source experiments/device/encoders.sh
fi
# Field model: time 120 steps, then size the run to FIELD_S seconds.
# FIELD_S=auto: whatever is left of this call (training ends by ~550 s) after a ~45 s timing run.
FIELD_S=${FIELD_S:-auto}
END=${END:-550}
[ "$FIELD_S" = auto ] && FIELD_S=$(( END - ($(date +%s) - t0) - 45 - 30 ))
# Without the encoder step the whole run must end inside this call: cap it (timing run, export).
CAP=$(( END - ($(date +%s) - t0) - 45 - 45 ))
[ "$ENCODER" = 1 ] || [ "$FIELD_S" -le "$CAP" ] || FIELD_S=$CAP
[ "$FIELD_S" -gt 100 ] || { echo "FIELD_S=$FIELD_S: field training skipped"; exit 0; }
python3 -m mango_jax train --workdir /tmp/runs/ftime --no-progress --config.epochs=0.1 \
  --config.log_every=40 --config.eval_every=100000 --config.val_max=24 > $L/field_timing.log 2>&1
# The best logged window of metrics.jsonl (the first includes compilation, the summary the eval).
SPS=$(python3 -c "import json,sys; print(max(json.loads(l).get('steps_per_s', 0) for l in open(sys.argv[1]) if l.startswith('{')))" /tmp/runs/ftime/metrics.jsonl)
SPS=${SPS:-50}
EPOCHS=$(python3 -c "print(round(min(150.0, $SPS * ($FIELD_S - 45) * 24 / 18935), 2))")
echo "field timing: $SPS steps/s -> epochs $EPOCHS" | tee -a $OUT/device.txt
EVAL=$(python3 -c "print(max(500, int($EPOCHS * 18935 / 24 / 8)))")
ARGS="--config.epochs=$EPOCHS --config.eval_every=$EVAL --config.ckpt_every=$EVAL --config.time_limit_s=$FIELD_S" \
  WAIT=$(( END + 5 - ($(date +%s) - t0) )) bash experiments/device/field_train.sh
cp /tmp/runs/field.log $L/field_train.log 2>/dev/null
echo "call wall $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
