#!/usr/bin/env bash
# Run: run(command="bash experiments/device/bench_realise.sh", carry=[".whl_slim"])
# Synthesis speed (field network + realisation, no simulation) of the package's release on the
# device's GPU: experiments/bench_realise.py, batches 100 and 1000 (HANDS, default all four).
set -uo pipefail
source experiments/device/setup.sh   # wheels, paths, assets (when carried), device.txt
t0=$(date +%s)
timeout ${TL:-240} python3 experiments/bench_realise.py --hands ${HANDS:-barrett,allegro,shadowhand,sharpawave} \
  --batches ${BATCHES:-1000,100} --out $OUT/bench_realise.json 2>&1 | grep -v Warn | tee $OUT/bench_realise.log
echo "call wall $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
