#!/usr/bin/env bash
# Run here (not on the device): `bash experiments/device/aside.sh out` before a call whose carry
# would pass 64 MiB, `bash experiments/device/aside.sh back` right after it, and never commit in
# between (`list` prints the folders and their sizes). Moves the tracked folders no device script
# reads (Table II's Gaussian variants, the graspdata caches, the fidelity record, the sheets and the
# committed Table I and II results) to ../aside beside the checkout.
set -euo pipefail
cd "$(dirname "$0")/../.."
A=../aside
P="mango_jax/data/gaussians/g64 mango_jax/data/gaussians/g128 mango_jax/data/gaussians/g512
   mango_jax/data/gaussians/mesh_fitted mango_jax/data/gaussians/point_cloud
   experiments/results/fidelity.json experiments/results/gaussians_sheet.png
   experiments/results/gaussians_variants_sheet.png experiments/results/graspdata_baseline
   experiments/results/graspdata_candidates experiments/results/ablations_e10
   experiments/results/table1_v2 experiments/results/table1_v3 experiments/results/table1_v3r4
   experiments/results/table1_tgt
   experiments/results/val_floor"
# A staged field run (experiments/results/field_v2: the v2 encoder pair and the checkpoint, about 27 MB)
# travels only to the call that resumes it, FIELD=1, which moves the package's v1 field release and
# nokin encoder and the staged nokin encoder (that run reads none of them) out instead.
F="mango_jax/data/field_model.msgpack mango_jax/data/robot_encoder_nokin.msgpack
   experiments/results/field_v2/robot_encoder_nokin.msgpack"
S="experiments/results/field_v2"
# ABL=1 (ablations.sh, which reads the primitive variants): only the caches, the record and the sheets.
Q="experiments/results/fidelity.json experiments/results/gaussians_sheet.png
   experiments/results/gaussians_variants_sheet.png experiments/results/graspdata_baseline
   experiments/results/graspdata_candidates experiments/results/ablations_e10
   experiments/results/table1_v2 experiments/results/table1_v3 experiments/results/table1_v3r4
   experiments/results/table1_tgt
   experiments/results/val_floor"
[ "${FIELD:-0}" = 1 ] && OUTP="$P $F" || OUTP="$P $S"
[ "${ABL:-0}" = 1 ] && [ "${FIELD:-0}" = 1 ] && { echo "aside.sh: ABL=1 and FIELD=1 exclude each other" >&2; exit 2; }
[ "${ABL:-0}" = 1 ] && OUTP="$Q $S"
case "${1:-}" in
  out)  for p in $OUTP; do [ -e "$p" ] && mkdir -p "$A/$(dirname "$p")" && mv "$p" "$A/$p"; done ;;
  # back: whatever either kind of `out` moved; a folder merges into one that is there
  back) for p in $F $P $S; do
          [ -e "$A/$p" ] || continue; mkdir -p "$(dirname "$p")"
          if [ -d "$A/$p" ] && [ -d "$p" ]; then cp -a "$A/$p/." "$p/" && rm -rf "$A/$p"; else mv "$A/$p" "$p"; fi
        done ;;
  list) for p in $OUTP; do [ -e "$p" ] && du -sh "$p"; done; exit 0 ;;
  *) echo "usage: [FIELD=1 | ABL=1] bash experiments/device/aside.sh out|back|list" >&2; exit 2 ;;
esac
echo "tracked files missing from the checkout: $(git status --short | grep -c '^ D' || true)"
