#!/usr/bin/env bash
# Run: run(command="END=450 bash experiments/device/encoder_bench.sh", carry=[".whl_slim"])
# A short call: the robot encoder v2 pair (encoders.sh: trained concurrently, evaluated with the
# gradient-norm ratio, exported; record encoder_v2.json), then, in what is left of END s, the
# synthesis speed (bench_realise.py, the package's field release; its speed does not depend on
# which encoder's weights are in the package).
set -uo pipefail
source experiments/device/setup.sh   # wheels, paths, assets (when carried), device.txt
L=/tmp/logs; mkdir -p $L; trap 'tar czf $OUT/logs.tgz -C /tmp logs' EXIT
t0=$(date +%s); END=${END:-450}
ENC_TL=${ENC_TL:-150} source experiments/device/encoders.sh
git checkout -q HEAD -- mango_jax/data/robot_encoder.msgpack mango_jax/data/robot_encoder_nokin.msgpack
left=$(( END - ($(date +%s) - t0) - 10 ))
[ $left -gt 60 ] && timeout $left python3 experiments/bench_realise.py --hands ${HANDS:-barrett,allegro} \
  --batches ${BATCHES:-1000,100} --out $OUT/bench_realise.json --record $OUT/realise_speed_gpu.json 2>&1 | grep -v Warn | tail -25
echo "call wall $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
