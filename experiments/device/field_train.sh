#!/usr/bin/env bash
# Device call(s): train the field model in a detached process (it outlives this call while the
# machine stays held), wait up to WAIT s, then return metrics, the log and a release exported
# from the latest checkpoint. Call again (within the machine's idle window) to keep waiting.
# ARGS: extra train arguments, only used when the run starts. Example:
#   ARGS="--config.epochs=150" WAIT=560 bash experiments/device/field_train.sh
set -uo pipefail
if [ ! -d /tmp/site/mujoco ]; then
  python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target /tmp/site .whl_slim/*.whl || exit 1
fi
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
export JAX_COMPILATION_CACHE_DIR=/tmp/jaxcache
WD=${WD:-/tmp/runs/field}; LOG=$WD.log; WAIT=${WAIT:-560}; OUTD=${OUT:-/tmp/out}
mkdir -p $(dirname $WD) $OUTD
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader >> $OUTD/device.txt 2>&1
git rev-parse HEAD >> $OUTD/device.txt 2>/dev/null; git status --short mango_jax >> $OUTD/device.txt
t0=$(date +%s)
if ! pgrep -f "mango_jax train --workdir $WD" > /dev/null; then
  if [ -f $WD/done ]; then echo "run already finished"; else
    echo "starting: $ARGS"
    XLA_PYTHON_CLIENT_MEM_FRACTION=0.7 setsid nohup python3 -m mango_jax train --workdir $WD --no-progress ${ARGS:-} > $LOG 2>&1 < /dev/null &
    sleep 2
  fi
fi
while pgrep -f "mango_jax train --workdir $WD" > /dev/null && [ $(( $(date +%s) - t0 )) -lt $WAIT ]; do
  sleep 20
  tail -c 300 $WD/metrics.jsonl 2>/dev/null | tail -1 | cut -c1-300; echo
done
if ! pgrep -f "mango_jax train --workdir $WD" > /dev/null; then touch $WD/done; echo "training process ended"; fi
tail -5 $LOG
F=/tmp/field_logs; mkdir -p $F; cp $WD/metrics.jsonl $WD/config.json $F/ 2>/dev/null; cp $LOG $F/train.log
tar czf $OUTD/field_logs.tgz -C /tmp field_logs
XLA_PYTHON_CLIENT_MEM_FRACTION=0.15 python3 -m mango_jax train export --workdir $WD --out $OUTD/field_model.msgpack 2>&1 | tail -2
echo "call wall $(( $(date +%s) - t0 )) s"
