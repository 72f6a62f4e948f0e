#!/usr/bin/env bash
# Run: run(command="TL=540 HANDS=shadowhand bash experiments/device/robust_rounds.sh", carry=[".whl_slim", ".devassets"])
# (carry limit: move experiments/results/graspdata_baseline, mango_jax/data/field_model.msgpack and
# robot_encoder_nokin.msgpack out of the checkout for the call; it reads the candidates)
# Training set v2, the pairs short of 80 robust grasps within 10 mm (issue 18 item 3): `data data
# --config.keep=robust` on the committed set, synthesis on the GPU, the nominal and robust judges
# (MuJoCo C) on the host's cores, until TL s; then the robust judge of the re-kept pairs
# (`data robust-judge`, what `make robust` runs) in what is left. Returns robust_rounds.tgz: the new
# and changed candidate, round-label, pair and judge files, to unpack over the checkout and follow
# with `make robust` here (merges; judges what the call did not reach).
set -uo pipefail
source experiments/device/setup.sh   # wheels, paths, assets (when carried), device.txt
t0=$(date +%s); TL=${TL:-540}; touch /tmp/t_start
G=mango_jax/data/grasps C=experiments/results/graspdata_candidates J=experiments/results/robust_trainset_all
timeout $(( TL - 120 )) python3 -m mango_jax data data --hands ${HANDS//,/ } --grasps $G --candidates $C \
  --config.keep=robust --backend c --nthread 15 --max-minutes $(( (TL - 240) / 60 )) 2>&1 | grep -v Warn | tail -40
left=$(( TL - ($(date +%s) - t0) - 20 ))
[ $left -gt 30 ] && timeout $left python3 -m mango_jax data robust-judge --grasps $G --judged $J \
  --hands ${HANDS//,/ } --nthread 15 2>&1 | grep -v Warn | tail -10
find $G $C ${C}_robust $J -newer /tmp/t_start -type f -name '*.npz' | tar czf $OUT/robust_rounds.tgz -T -
echo "call wall $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
