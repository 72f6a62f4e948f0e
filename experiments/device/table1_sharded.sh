#!/usr/bin/env bash
# Run on a kind with several GPUs (issue 23 item 2), e.g.
#   run(command="TL=480 bash experiments/device/table1_sharded.sh", carry=[".whl_slim", ".devassets"],
#       kind="nvidia-h100-x2")
# Table I as table1.sh, split over every GPU of the host: one `eval run --shard i/N` process per GPU
# (CUDA_VISIBLE_DEVICES=i; the shards write disjoint (hand, split, object, seed) files into one
# folder), then `eval table` over all of them. Each process's C judge gets its share of the cores.
# Resumable like table1.sh: unpack the returned eval.tgz into runs/eval and rerun.
set -uo pipefail
source experiments/device/setup.sh   # wheels, paths, assets (when carried), device.txt
TL=${TL:-480}; ED=${ED:-/tmp/eval}
EVAL_ARGS=${EVAL_ARGS:---config.seeds=0 --config.backends=c,mjx}
N=$(nvidia-smi -L | wc -l); NT=$(( $(nproc) / N ))
echo "gpus $N, C threads per shard $NT" | tee -a $OUT/device.txt
t0=$(date +%s)
for i in $(seq 0 $((N - 1))); do
  CUDA_VISIBLE_DEVICES=$i timeout $TL python3 -m mango_jax eval run --out $ED --no-progress --shard $i/$N \
    --config.nthread=$NT $EVAL_ARGS > /tmp/eval_run_$i.log 2>&1 &
done
wait
echo "eval run (N=$N shards) after $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
for i in $(seq 0 $((N - 1))); do tail -n 3 /tmp/eval_run_$i.log; cp /tmp/eval_run_$i.log $ED/; done
python3 -m mango_jax eval table --out $ED --markdown $ED/table1.md 2>&1 | tail -n 12
tar czf $OUT/eval.tgz -C $(dirname $ED) $(basename $ED)
echo "call wall $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
