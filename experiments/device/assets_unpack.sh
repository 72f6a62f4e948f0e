# Sourced on the device: unpack .devassets/ (see assets_pack.sh) and point the project at it.
mkdir -p /tmp/assets /tmp/cache
[ -d /tmp/assets/objects ] || tar xJf .devassets/objects.tar.xz -C /tmp/assets
[ -d /tmp/assets/hands ] || tar xJf .devassets/hands.tar.xz -C /tmp/assets
export MANGO_ASSETS=/tmp/assets MANGO_CACHE=/tmp/cache
