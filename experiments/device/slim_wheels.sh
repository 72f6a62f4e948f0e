#!/usr/bin/env bash
# Wheels for the GPU machine in .whl_slim/ (git-ignored), small enough to travel beside the
# repository (64 MiB per call): the mujoco wheel without its viewer/studio extras and the
# filament renderer, mujoco-mjx without its test models, plus trimesh, manifold3d (its boolean
# union: an object's mass), rtree, tqdm and yourdfpy.
# Run from the repository root: bash experiments/device/slim_wheels.sh
set -euo pipefail
top=$(git rev-parse --show-toplevel); cd "$top"
grep -qx '/.whl_slim/' .git/info/exclude 2>/dev/null || echo '/.whl_slim/' >> .git/info/exclude
bash ../shared/tools/device_wheels.sh tqdm "manifold3d>=2.3,<5" > /dev/null
rm -rf .whl_slim /tmp/slimw && mkdir -p .whl_slim /tmp/slimw/a /tmp/slimw/b
(cd /tmp/slimw/a && unzip -q "$top"/.whl/mujoco-3.17.0-*.whl && rm -rf mujoco/experimental mujoco/_render_filament* \
  && r=$(ls -d mujoco-*.dist-info)/RECORD && grep -v '^mujoco/experimental\|_render_filament' "$r" > r.tmp && mv r.tmp "$r" \
  && zip -q -r "$top"/.whl_slim/$(basename "$top"/.whl/mujoco-3.17.0-*.whl) mujoco mujoco-*.dist-info)
(cd /tmp/slimw/b && unzip -q "$top"/.whl/mujoco_mjx-3.17.0-*.whl && rm -rf mujoco/mjx/test_data \
  && r=$(ls -d mujoco_mjx-*.dist-info)/RECORD && grep -v 'test_data' "$r" > r.tmp && mv r.tmp "$r" \
  && zip -q -r "$top"/.whl_slim/$(basename "$top"/.whl/mujoco_mjx-3.17.0-*.whl) mujoco mujoco_mjx-*.dist-info)
cp .whl/trimesh-*.whl .whl/manifold3d-*.whl .whl/rtree-*.whl .whl/tqdm-*.whl .whl/yourdfpy-*.whl .whl_slim/
du -sh .whl_slim
