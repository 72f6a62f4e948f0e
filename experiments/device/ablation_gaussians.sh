#!/usr/bin/env bash
# Run: run(command="bash experiments/device/ablation_gaussians.sh", carry=[".whl_slim", ".devassets"])
# after `bash experiments/device/slim_wheels.sh` and `bash experiments/device/assets_pack.sh` here.
# Table II's G variants: Gaussians at G = 64 / 128 / 512 for all 87 benchmark objects in one call
# (`python -m mango_jax gaussians budgets`: one densification per object shared by the three G,
# BATCH objects per vmapped call, the committed fits' cpu preset so only G differs from G = 256).
# Stops by END s; per (object, G) resumable: fits already in the tree (mango_jax/data/gaussians/g*)
# are kept, so a second call finishes the rest.
# Returns gaussians_budgets.tgz: unpack here with `tar xzf gaussians_budgets.tgz -C mango_jax/data/gaussians`
# (g64/, g128/, g512/; about 4 MB), and logs.tgz.
set -uo pipefail
source experiments/device/setup.sh   # wheels, paths, assets (when carried), device.txt
END=${END:-540}; BATCH=${BATCH:-8}; BUDGETS=${BUDGETS:-64,128,512}; GB=/tmp/gbudgets
t0=$(date +%s)
L=/tmp/logs; mkdir -p $L $GB
finish() {
  (cd $GB && tar czf $OUT/gaussians_budgets.tgz $(ls -d g* 2>/dev/null))
  tar czf $OUT/logs.tgz -C /tmp logs
  for g in ${BUDGETS//,/ }; do echo "g$g: $(ls $GB/g$g 2>/dev/null | grep -c '\.npz$') objects" | tee -a $OUT/device.txt; done
  echo "call wall $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
}
trap finish EXIT
# fits carried in the tree (an earlier call's, unpacked here) are the starting point
for g in ${BUDGETS//,/ }; do
  [ -d mango_jax/data/gaussians/g$g ] && mkdir -p $GB/g$g && cp -n mango_jax/data/gaussians/g$g/*.npz $GB/g$g/ 2>/dev/null
done
# SIGINT at the deadline: finished batches are on disk (atomic writes); the batch in flight is lost
timeout -s INT -k 15 $(( END - ($(date +%s) - t0) - 20 )) python3 -m mango_jax gaussians budgets --all \
  --budgets $BUDGETS --preset cpu --batch $BATCH --out $GB > $L/budgets.log 2>&1
echo "budgets rc $? after $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
grep -v '^budgets:' $L/budgets.log | tail -n 15
