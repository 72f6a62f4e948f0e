#!/usr/bin/env bash
# Run: run(command="bash experiments/device/encoder_robust.sh", carry=[".whl_slim", ".devassets"])
# after `bash experiments/device/slim_wheels.sh` and `bash experiments/device/assets_pack.sh` here.
# One device call, GPU and CPU side by side:
#  GPU: robot encoder v2 with and without L_kin (default length, concurrently), evaluated and
#       exported; then the synthesis speed (experiments/bench_realise.py, batches 100 and 1000).
#  CPU: the all-grasps robust judge (experiments/robust_judge.py --all) on the host's cores in
#       JOBS processes over disjoint pairs, until END s; finished pair files come back in robust.tgz
#       (unpack into experiments/results/robust_trainset_all here; the judge resumes from them).
set -uo pipefail
python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target /tmp/site .whl_slim/*.whl || exit 1
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1 JAX_COMPILATION_CACHE_DIR=/tmp/jaxcache
source experiments/device/assets_unpack.sh
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader | tee $OUT/device.txt
git rev-parse HEAD >> $OUT/device.txt 2>/dev/null; git status --short mango_jax experiments >> $OUT/device.txt; nproc >> $OUT/device.txt
L=/tmp/logs; mkdir -p $L; t0=$(date +%s); END=${END:-555}
R=experiments/results/robust_trainset_all
finish() { tar czf $OUT/robust.tgz -C $R . ; tar czf $OUT/logs.tgz -C /tmp logs; }
trap finish EXIT
# CPU: robust judge, JOBS processes, each its share of the remaining pairs (JAX kept off the GPU).
JOBS=${JOBS:-4}; NT=${NT:-3}
python3 - $JOBS ${HANDS:-allegro,barrett} > /tmp/shares.txt <<'P'
import sys, pathlib
jobs = int(sys.argv[1]); todo = []
for h in sys.argv[2].split(","):
    # last pair first: a judge running on the workstation meanwhile goes first to last
    for f in sorted(pathlib.Path(f"mango_jax/data/grasps/{h}").glob("*.npz"), reverse=True):
        if not pathlib.Path(f"experiments/results/robust_trainset_all/{h}/{f.name}").is_file():
            todo.append((h, f.stem))
for j in range(jobs):   # one line per job: "hand obj,obj;hand obj,..."
    mine = todo[j::jobs]
    print(";".join(f"{h} " + ",".join(o for hh, o in mine if hh == h) for h in dict.fromkeys(h for h, _ in mine)))
P
j=0
while IFS= read -r line; do
  [ -n "$line" ] || continue
  ( IFS=';'; for grp in $line; do h=${grp%% *}; o=${grp#* }
      rem=$(( END - ($(date +%s) - t0) )); [ $rem -gt 20 ] || break
      JAX_PLATFORMS=cpu timeout $rem python3 experiments/robust_judge.py --all --cascade --variants impratio_1,hand_hulls,object_16hulls,kp_x2,kp_x0.5,step_2ms --hands $h --objects $o --nthread $NT >> $L/robust_$j.log 2>&1
    done ) &
  j=$((j + 1))
done < /tmp/shares.txt
# GPU: encoder v2 pair.
source experiments/device/encoders.sh
# GPU: synthesis speed (the committed field release; the weights do not change the cost).
XLA_PYTHON_CLIENT_MEM_FRACTION=0.5 timeout $(( END - ($(date +%s) - t0) - 10 )) python3 experiments/bench_realise.py --out $OUT/bench_realise.json 2>&1 | grep -v Warn | tee $L/bench_realise.log
echo "bench done at $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
while [ $(( $(date +%s) - t0 )) -lt $END ] && pgrep -f robust_judge.py > /dev/null; do sleep 5; done
pkill -f robust_judge.py; sleep 1
ls $R/allegro | wc -l | tee -a $OUT/device.txt; ls $R/barrett 2>/dev/null | wc -l | tee -a $OUT/device.txt
echo "call wall $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
