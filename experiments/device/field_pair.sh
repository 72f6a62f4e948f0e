#!/usr/bin/env bash
# Run: run(command="END=550 bash experiments/device/field_pair.sh", carry=[".whl_slim"])
# One device call: the field model trained twice side by side on one GPU, run a (ARGS, lr LR_A)
# and run b (ARGS B_ARGS, lr LR_B), same data (the package's grasp set, robust where
# FieldDataConfig.grasps says so), same schedule shape, same seed and the same number of steps,
# sized by a concurrent timing run so that both end by END s; both exported. Defaults: the
# paper's lr against a faster one (LR_A=1e-5, LR_B=1e-4). The latent fed to the robot tokens:
#   LR_A=1e-4 LR_B=1e-4 B_ARGS="--config.net.z_tokens=true" END=550 bash experiments/device/field_pair.sh
# Returns field_model_a.msgpack, field_model_b.msgpack and logs.tgz (metrics_<a|b>.jsonl: the
# validation L_reg and contact-pair error to compare).
set -uo pipefail
source experiments/device/setup.sh   # wheels, paths, assets (when carried), device.txt
END=${END:-550}; LR_A=${LR_A:-1e-5}; LR_B=${LR_B:-1e-4}; ARGS=${ARGS:-}; B_ARGS=${B_ARGS:-}
L=/tmp/logs; mkdir -p $L /tmp/runs; trap 'tar czf $OUT/logs.tgz -C /tmp logs' EXIT
t0=$(date +%s)
export XLA_PYTHON_CLIENT_MEM_FRACTION=0.4
extra() { [ $1 = b ] && echo "$B_ARGS"; }
for k in a b; do
  python3 -m mango_jax train --workdir /tmp/runs/ftime_$k --no-progress --config.epochs=0.25 $ARGS $(extra $k) \
    --config.log_every=30 --config.eval_every=100000 --config.val_max=24 > $L/field_timing_$k.log 2>&1 &
done
wait
SPS=$(python3 -c "import json,sys; print(min(max(json.loads(l).get('steps_per_s', 0) for l in open(f) if l.startswith('{')) for f in sys.argv[1:]))" /tmp/runs/ftime_a/metrics.jsonl /tmp/runs/ftime_b/metrics.jsonl)
NTRAIN=$(grep -o '[0-9]* train grasps' $L/field_timing_a.log | head -1 | cut -d' ' -f1)
FIELD_S=$(( END - ($(date +%s) - t0) - 40 ))
EPOCHS=$(python3 -c "print(round(min(150.0, ${SPS:-20} * ($FIELD_S - 40) * 24 / ${NTRAIN:-18935}), 2))")
EVAL=$(python3 -c "print(max(300, int($EPOCHS * ${NTRAIN:-18935} / 24 / 8)))")
echo "concurrent timing ${SPS} steps/s each, ${NTRAIN} train grasps, at $(( $(date +%s) - t0 )) s -> $FIELD_S s, epochs $EPOCHS" | tee -a $OUT/device.txt
echo "a: lr $LR_A $ARGS | b: lr $LR_B $ARGS $B_ARGS" | tee -a $OUT/device.txt
for k in a b; do
  LR=$([ $k = b ] && echo $LR_B || echo $LR_A)
  python3 -m mango_jax train --workdir /tmp/runs/field_$k --no-progress --config.epochs=$EPOCHS --config.lr=$LR $ARGS $(extra $k) \
    --config.eval_every=$EVAL --config.ckpt_every=$EVAL --config.time_limit_s=$FIELD_S > $L/field_$k.log 2>&1 &
done
wait
echo "training done at $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
for k in a b; do
  tail -2 $L/field_$k.log | cut -c1-600
  cp /tmp/runs/field_$k/metrics.jsonl $L/metrics_$k.jsonl; cp /tmp/runs/field_$k/config.json $L/config_$k.json
  python3 -m mango_jax train export --workdir /tmp/runs/field_$k --out $OUT/field_model_$k.msgpack 2>&1 | tail -1
done
echo "call wall $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
