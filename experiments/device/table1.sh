#!/usr/bin/env bash
# Run: run(command="TL=480 bash experiments/device/table1.sh", carry=[".whl_slim", ".devassets"])
# after `bash experiments/device/slim_wheels.sh` and `bash experiments/device/assets_pack.sh` here.
# Table I with the committed field-model release (mango_jax/data/field_model.msgpack): synthesis on
# the GPU, judged by MuJoCo C on the machine's cores and by MJX. Resumable: the eval directory
# persists on the machine while it stays held, and every finished (hand, split, object, seed) is in
# the returned eval.tgz (unpack it into runs/eval here and `python -m mango_jax eval run` goes on).
# EVAL_ARGS: extra --config.KEY=VALUE overrides (default: seed 0 only, both judges).
set -uo pipefail
source experiments/device/setup.sh   # wheels, paths, assets (when carried), device.txt
TL=${TL:-480}; ED=${ED:-/tmp/eval}
EVAL_ARGS=${EVAL_ARGS:---config.seeds=0 --config.backends=c,mjx}
t0=$(date +%s)
timeout $TL python3 -m mango_jax eval run --out $ED --no-progress $EVAL_ARGS > /tmp/eval_run.log 2>&1
echo "eval run rc $? after $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
tail -n 20 /tmp/eval_run.log
python3 -m mango_jax eval table --out $ED --markdown $ED/table1.md 2>&1 | tail -n 12
cp /tmp/eval_run.log $ED/
tar czf $OUT/eval.tgz -C $(dirname $ED) $(basename $ED)
echo "call wall $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
