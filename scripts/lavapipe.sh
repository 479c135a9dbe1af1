#!/usr/bin/env bash
# Runs a command on a current lavapipe: Mesa 25's software Vulkan driver from Debian 12's
# backports, unpacked into .lavapipe/ (no root needed, the system's driver stays as it is).
#
#   scripts/lavapipe.sh                 fetch and unpack it (once), then say how to use it
#   scripts/lavapipe.sh CMD [ARGS...]   run CMD with it, e.g.
#       scripts/lavapipe.sh target/release/wgsph bench dam-break --backend cpu,gpu
#
# Why: Debian 12's own lavapipe (Mesa 22.3.6) loads every storage-buffer word whose address
# differs across its SIMD lanes in a scalar loop over the lanes; Mesa 25's gathers them in one
# vector load. The GPU path's neighbour passes are such loads, so its time on lavapipe depends
# on the driver by a quarter or more (`BENCHMARKS.md`). `wgsph bench` prints the driver's
# version with the device.
set -euo pipefail
cd "$(dirname "$0")/.."

DIR=.lavapipe
SUITE=bookworm-backports
LIB="$PWD/$DIR/root/usr/lib/x86_64-linux-gnu"
ICD="$PWD/$DIR/lvp_icd.json"

if [[ ! -f "$ICD" ]]; then
    mkdir -p "$DIR/deb" "$DIR/lists/partial"
    echo "deb http://deb.debian.org/debian $SUITE main" > "$DIR/sources.list"
    # Its own package lists and sources, so that nothing of the system's apt changes.
    o="-oDir::Etc::SourceList=$PWD/$DIR/sources.list -oDir::Etc::SourceParts=/dev/null"
    o="$o -oDir::State::Lists=$PWD/$DIR/lists -oAPT::Architecture=amd64 -oDebug::NoLocking=1"
    # shellcheck disable=SC2086
    apt-get $o update -qq
    # The driver and the newer libdrm it links against.
    # shellcheck disable=SC2086
    (cd "$DIR/deb" && apt-get $o download mesa-vulkan-drivers/$SUITE libdrm2/$SUITE \
        libdrm-amdgpu1/$SUITE)
    for f in "$DIR"/deb/*.deb; do dpkg -x "$f" "$DIR/root"; done
    # The manifest, pointing at the unpacked library.
    sed "s|\"library_path\": \"[^\"]*\"|\"library_path\": \"$LIB/libvulkan_lvp.so\"|" \
        "$DIR/root/usr/share/vulkan/icd.d/lvp_icd.json" > "$ICD"
fi

if [[ $# -eq 0 ]]; then
    echo "lavapipe unpacked in $DIR/; run a command on it with: $0 CMD [ARGS...]"
    exit 0
fi
export LD_LIBRARY_PATH="$LIB${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
export VK_DRIVER_FILES="$ICD"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
exec "$@"
