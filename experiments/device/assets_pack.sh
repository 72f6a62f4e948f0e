#!/usr/bin/env bash
# Pack what a device call needs from outside the repository into .devassets/ (git-ignored, carried):
# the benchmark meshes and hand URDFs as xz tarballs (about 7 MB). The convex decompositions, both the
# nominal 8 hulls and the robust variant's 16, are package data (mango_jax/data/convex).
# On the device: `source experiments/device/assets_unpack.sh` sets MANGO_ASSETS and MANGO_CACHE.
set -euo pipefail
top=$(git rev-parse --show-toplevel); cd "$top"
grep -qx '/.devassets/' .git/info/exclude 2>/dev/null || echo '/.devassets/' >> .git/info/exclude
A=${MANGO_ASSETS:-../shared/assets}
rm -rf .devassets && mkdir -p .devassets
tar cJf .devassets/objects.tar.xz -C "$A" objects
tar cJf .devassets/hands.tar.xz -C "$A" hands manifest.json splits
du -sh .devassets
