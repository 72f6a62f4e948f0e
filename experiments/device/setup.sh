# Sourced by every device script: install the carried wheels once per machine, point Python at
# them and the checkout, unpack the carried assets (when .devassets is carried), and start
# $OUT/device.txt (card, commit, local changes, cores).
# (the import check: a wheel missing from .whl_slim fails here, not in a detached job; manifold3d once did)
[ -f /tmp/site/.ok ] || { python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target /tmp/site .whl_slim/*.whl \
  && PYTHONPATH=/tmp/site python3 -c "import mujoco.mjx, trimesh, manifold3d, rtree, yourdfpy, tqdm" && touch /tmp/site/.ok; } || exit 1
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1 JAX_COMPILATION_CACHE_DIR=/tmp/jaxcache
[ -d .devassets ] && source experiments/device/assets_unpack.sh
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader | tee $OUT/device.txt
git rev-parse HEAD >> $OUT/device.txt 2>/dev/null; git status --short mango_jax | grep -v '^ D' >> $OUT/device.txt; nproc >> $OUT/device.txt
# `import mango_jax` adds --xla_cpu_multi_thread_eigen=false (results/cpu_hang.md); an XLA that did
# not know the flag would abort every process, so keep the guard only where this jaxlib accepts it
# (probed once per machine; the answer is kept in /tmp/eigen_guard).
[ -f /tmp/eigen_guard ] || { XLA_FLAGS=--xla_cpu_multi_thread_eigen=false JAX_PLATFORMS=cpu python3 -c \
  "import jax; jax.numpy.ones(1).block_until_ready()" > /dev/null 2>&1 && echo on || echo off; } > /tmp/eigen_guard
[ "$(cat /tmp/eigen_guard)" = off ] && export MANGO_JAX_EIGEN_THREADS=1
echo "cpu eigen guard: $([ "${MANGO_JAX_EIGEN_THREADS:-}" = 1 ] && echo off || echo on)" | tee -a $OUT/device.txt
