# Sourced by the device scripts (needs L, OUT, t0; ENC_TL seconds, default 300): the robot encoder
# v2 with and without L_kin, trained concurrently on the GPU, evaluated (results record
# $OUT/encoder_v2.json), exported to $OUT and into the package on the device.
ARGS="--no-progress --config.time_limit_s=${ENC_TL:-300}"
XLA_PYTHON_CLIENT_MEM_FRACTION=0.3 python3 -m mango_jax pretrain train --workdir runs/pretrain $ARGS > $L/train_kin.log 2>&1 &
p1=$!
XLA_PYTHON_CLIENT_MEM_FRACTION=0.3 python3 -m mango_jax pretrain train --workdir runs/pretrain_nokin --config.no_kin=true $ARGS > $L/train_nokin.log 2>&1 &
p2=$!
wait $p1; wait $p2
echo "encoder train wall $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
tail -n 2 runs/pretrain/metrics.jsonl runs/pretrain_nokin/metrics.jsonl | cut -c1-300
python3 -m mango_jax pretrain evaluate --workdir runs/pretrain --workdir runs/pretrain_nokin --out $OUT/pretrain_eval.json --record $OUT/encoder_v2.json 2>&1 | grep -v Warn | tee $L/eval.log
python3 -m mango_jax pretrain export --workdir runs/pretrain --out $OUT/robot_encoder.msgpack
python3 -m mango_jax pretrain export --workdir runs/pretrain_nokin --out $OUT/robot_encoder_nokin.msgpack
cp $OUT/robot_encoder.msgpack $OUT/robot_encoder_nokin.msgpack mango_jax/data/
for r in pretrain pretrain_nokin; do cp runs/$r/metrics.jsonl $L/metrics_$r.jsonl; done
echo "encoder done at $(( $(date +%s) - t0 )) s" | tee -a $OUT/device.txt
