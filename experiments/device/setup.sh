# Sourced by every device script: install the carried wheels once per machine, point Python at
# them and the checkout, unpack the carried assets (when .devassets is carried), and start
# $OUT/device.txt (card, commit, local changes, cores).
[ -d /tmp/site/mujoco ] || python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target /tmp/site .whl_slim/*.whl || exit 1
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1 JAX_COMPILATION_CACHE_DIR=/tmp/jaxcache
[ -d .devassets ] && source experiments/device/assets_unpack.sh
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader | tee $OUT/device.txt
git rev-parse HEAD >> $OUT/device.txt 2>/dev/null; git status --short mango_jax | grep -v '^ D' >> $OUT/device.txt; nproc >> $OUT/device.txt
