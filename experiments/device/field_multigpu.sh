#!/usr/bin/env bash
# Run: run(command="bash experiments/device/field_multigpu.sh", carry=[".whl_slim"], kind="nvidia-h100-x8")
# (any kind with several GPUs; issue 23 item 3). One call: the field model at the paper's batch
# (24, split over the GPUs) for STEPS steps on 1 GPU and on all N GPUs of the host (strong
# scaling: same data stream, so the same losses), then at 24 per GPU on all N (weak scaling);
# steps/s, epoch time and the final validation loss of each, as field_multigpu.json + logs.tgz.
set -uo pipefail
source experiments/device/setup.sh   # wheels, paths, assets (when carried), device.txt
N=$(nvidia-smi -L | wc -l); STEPS=${STEPS:-3000}; L=/tmp/logs; mkdir -p $L
trap 'tar czf $OUT/logs.tgz -C /tmp logs' EXIT
t0=$(date +%s)
run() {   # name, visible GPUs, batch: the first STEPS steps of the full schedule
  CUDA_VISIBLE_DEVICES=$2 timeout ${TL:-170} python3 -m mango_jax train --workdir /tmp/runs/$1 --no-progress \
    --config.batch_size=$3 --config.stop_at_step=$STEPS --config.eval_every=$STEPS --config.ckpt_every=100000 \
    --config.log_every=200 > $L/$1.log 2>&1
  cp /tmp/runs/$1/metrics.jsonl $L/metrics_$1.jsonl 2>/dev/null
  echo "$1 done at $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
}
ALL=$(seq -s, 0 $(( N - 1 )))
run gpu1_b24 0 24
run gpu${N}_b24 $ALL 24
run gpu${N}_b$(( 24 * N )) $ALL $(( 24 * N ))
python3 - "$N" > $OUT/field_multigpu.json <<'PY'
import json, sys, glob
out = {}
for f in sorted(glob.glob("/tmp/logs/*.log")):
    lines = [l for l in open(f) if l.startswith("{") and "total_steps" in l]
    if lines:
        s = json.loads(lines[-1]); name = f.split("/")[-1][:-4]
        rows = [json.loads(l) for l in open(f"/tmp/logs/metrics_{name}.jsonl")]
        val = [r["val"]["all"]["l_reg"] for r in rows if "val" in r]
        out[name] = dict(steps=s["step"], steps_per_s=s.get("steps_per_s"), wall_s=s["wall_s"],
                         stopped=s["stopped"], val_l_reg=val[-1] if val else None)
print(json.dumps(dict(gpus=int(sys.argv[1]), runs=out), indent=1))
PY
cat $OUT/field_multigpu.json
echo "call wall $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
