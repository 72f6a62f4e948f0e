#!/usr/bin/env bash
# Run here (not on the device): `bash experiments/device/aside.sh out` before a call whose carry
# would pass 64 MiB, `bash experiments/device/aside.sh back` right after it, and never commit in
# between (`list` prints the folders and their sizes). Moves the tracked folders no device script reads (Table II's Gaussian variants, the
# graspdata caches, the fidelity record and the sheets) to ../aside beside the checkout.
set -euo pipefail
cd "$(dirname "$0")/../.."
A=../aside
P="mango_jax/data/gaussians/g64 mango_jax/data/gaussians/g128 mango_jax/data/gaussians/g512
   mango_jax/data/gaussians/mesh_fitted mango_jax/data/gaussians/point_cloud
   experiments/results/fidelity.json experiments/results/gaussians_sheet.png
   experiments/results/gaussians_variants_sheet.png experiments/results/graspdata_baseline
   experiments/results/graspdata_candidates"
case "${1:-}" in
  out)  for p in $P; do [ -e "$p" ] && mkdir -p "$A/$(dirname "$p")" && mv "$p" "$A/$p"; done ;;
  back) for p in $P; do [ -e "$A/$p" ] && mkdir -p "$(dirname "$p")" && mv "$A/$p" "$p"; done ;;
  list) for p in $P; do [ -e "$p" ] && du -sh "$p"; done; exit 0 ;;
  *) echo "usage: bash experiments/device/aside.sh out|back|list" >&2; exit 2 ;;
esac
echo "tracked files missing from the checkout: $(git status --short | grep -c '^ D' || true)"
