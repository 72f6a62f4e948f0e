#!/usr/bin/env bash
# Run: run(command="TL=400 bash experiments/device/sim_pool.sh", carry=[".whl_slim", ".devassets"])
# Issue 18 item 5: MJX vs MuJoCo C vs C with its other collider on the committed pool
# (experiments/results/sim_agreement_pool_grasps.npz, 1,200 synthesised grasps per seen hand).
# The C and C-MPR results are committed (judged on a CPU, --judges c,mpr); this call adds MJX
# into copies of them (JUDGES=c,mjx,mpr judges all three here); results in $OUT
# (sim_agreement_pool.json, per-grasp sim_agreement_pool.<hand>.npz), written after every BLOCK objects
# (default 29, a third of a hand: a call cut short still returns what it judged).
set -uo pipefail
source experiments/device/setup.sh
t0=$(date +%s)
timeout ${TL:-400} python3 experiments/sim_agreement_pool.py --out $OUT/sim_agreement_pool.json --threads $(nproc) \
  --start-from experiments/results \
  --judges ${JUDGES:-mjx} --block ${BLOCK:-29} --time-limit $(( ${TL:-400} - 20 )) 2>&1 | grep -v Warn | tee $OUT/pool.log | tail -8
echo "call wall $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
