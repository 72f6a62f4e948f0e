#!/usr/bin/env bash
# Run: run(command="bash experiments/device/speed_v2.sh", carry=[".whl_slim", ".devassets"])
# Issue 18 item 6 (protocol v2 speed on a realistic object) and issue 19 item 5 (synthesis speed),
# on one card, nothing else running: the simulation test on an 8-hull object (ycb+mustard_bottle),
# MJX at B=4096 (one object; with MIXED=8 also the batch spread over 8 objects as Table I judges
# it) against MuJoCo C on all cores; then the release's synthesis speed (SYN_TL=0 skips it). Each
# part has a time budget, so the call returns what it measured.
#   SIM_HANDS   hands of the simulation bench (default the two not measured on 2026-12-25)
#   BATCHES     MJX batch sizes (1024,4096 tells whether a call of 1,024 costs as much as 4,096)
#   MIXED       objects of the mixed batch (0: none)
set -uo pipefail
source experiments/device/setup.sh
t0=$(date +%s)
timeout ${SIM_TL:-400} python3 experiments/bench_sim.py --object ycb+mustard_bottle \
  --hands ${SIM_HANDS:-allegro,sharpawave} --batches ${BATCHES:-4096} --mixed ${MIXED:-0} \
  --c-batch 512 --c-threads $(nproc) --budget $(( ${SIM_TL:-400} - 60 )) --out $OUT/bench_sim_v2.json 2>&1 \
  | grep -v Warn | grep '^{' | tee $OUT/bench_sim_v2.log
echo "sim bench done at $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
[ "${SYN_TL:-0}" -gt 0 ] && timeout ${SYN_TL} python3 experiments/bench_realise.py --hands ${HANDS:-barrett,allegro,shadowhand,sharpawave} \
  --batches 1000,100 --out $OUT/bench_realise.json 2>&1 | grep -v Warn | tail -12 | tee $OUT/bench_realise.log
echo "call wall $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
