#!/usr/bin/env bash
# Run: run(command="bash experiments/device/bench_realise.sh", carry=[".whl_slim"])
# Synthesis speed (field network + realisation, no simulation) of the package's release on the
# device's GPU: experiments/bench_realise.py, batches 100 and 1000 (HANDS, default all four).
# REF=1 first times the einsum field of before the fused form (bench_realise_ref.json), on the
# same card, so the two arms compare. RESTARTS=K times K starts per grasp (bench_realise_r<K>.json).
# TARGETS=1 first times the default, then the targets stage (target_steps=800 lambda_target=300,
# plus TSET, e.g. TSET=target_residual=log; bench_realise_targets.json) on the same card.
set -uo pipefail
source experiments/device/setup.sh   # wheels, paths, assets (when carried), device.txt
t0=$(date +%s)
H=${HANDS:-barrett,allegro,shadowhand,sharpawave}
if [ "${REF:-0}" = 1 ]; then
  timeout 120 python3 -m experiments.bench_field_fused --batch 1000 2>&1 | grep '^{' | tee $OUT/field_fused.json
  timeout ${TL_REF:-150} python3 experiments/bench_realise.py --hands $H --batches ${BATCHES:-1000,100} \
    --reference-field --out $OUT/bench_realise_ref.json 2>&1 | grep -v Warn | tee $OUT/bench_realise_ref.log
fi
K=${RESTARTS:-1}; [ "$K" = 1 ] && N=bench_realise || N=bench_realise_r$K
timeout ${TL:-240} python3 experiments/bench_realise.py --hands $H --restarts $K \
  --batches ${BATCHES:-1000,100} --out $OUT/$N.json 2>&1 | grep -v Warn | tee $OUT/$N.log
if [ "${TARGETS:-0}" = 1 ]; then
  timeout ${TL_T:-240} python3 experiments/bench_realise.py --hands $H --restarts $K --batches ${BATCHES:-1000,100} \
    --set target_steps=800 lambda_target=300 ${TSET:-} --out $OUT/bench_realise_targets.json 2>&1 | grep -v Warn \
    | tee $OUT/bench_realise_targets.log
fi
echo "call wall $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
