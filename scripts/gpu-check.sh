#!/usr/bin/env bash
# GPU check for a machine with an NVIDIA GPU (e.g. an H100 with no network and perhaps no
# system Vulkan loader): runs the GPU tests and prints a benchmark table, in one call of
# under 10 minutes.
#
#   scripts/gpu-check.sh pack   on a build machine: builds the release binary and the GPU test
#                               executables, strips them, and downloads the Vulkan loader's
#                               Debian packages into .gpu-check/ (ignored by git; carry it).
#   scripts/gpu-check.sh [OUT]  on the GPU machine: sets up the loader, runs the GPU tests with
#                               WGSPH_REQUIRE_GPU=1, then `wgsph bench`; the table goes to
#                               stdout and, with OUT, to OUT/gpu-check.md.
#
# Without .gpu-check/bin it builds with cargo (needs the crates: network or a vendored copy).
# Environment: BENCH_SIZES (fluid particle counts, default 100000,1000000,4000000),
# BENCH_STEPS (default 20).
set -euo pipefail
cd "$(dirname "$0")/.."
PACK=.gpu-check

if [[ "${1:-}" == "pack" ]]; then
    mkdir -p "$PACK/bin" "$PACK/deb"
    cargo build --release
    cp target/release/wgsph "$PACK/bin/"
    # The test executables that need an adapter.
    for t in gpu_parity; do
        exe=$(cargo test --release --no-run --test "$t" --message-format=json 2>/dev/null |
            python3 -c 'import json,sys
for l in sys.stdin:
    m=json.loads(l)
    if m.get("reason")=="compiler-artifact" and m.get("executable"): print(m["executable"])' | tail -1)
        cp "$exe" "$PACK/bin/$t"
    done
    strip "$PACK"/bin/* || true
    (cd "$PACK/deb" && apt-get download libvulkan1 2>/dev/null) ||
        echo "note: could not download libvulkan1; the GPU machine must have a Vulkan loader"
    grep -qx "/$PACK/" .git/info/exclude 2>/dev/null || echo "/$PACK/" >> .git/info/exclude
    du -sh "$PACK"
    exit 0
fi

OUT=${1:-}
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp}
export WGSPH_REQUIRE_GPU=1
export WGPU_BACKEND=${WGPU_BACKEND:-vulkan}

# Vulkan loader: the system's, else the one unpacked from the brought .deb files.
if ! ldconfig -p 2>/dev/null | grep -q 'libvulkan.so.1'; then
    debs=("$PACK"/deb/*.deb)
    if [[ -e "${debs[0]}" ]]; then
        mkdir -p /tmp/vulkan-loader
        for f in "${debs[@]}"; do dpkg-deb -x "$f" /tmp/vulkan-loader; done
        lib=$(dirname "$(find /tmp/vulkan-loader -name 'libvulkan.so.1*' | head -1)")
        export LD_LIBRARY_PATH="$lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
        echo "Vulkan loader: unpacked into $lib"
    else
        echo "error: no Vulkan loader on this machine and none brought in $PACK/deb (run '$0 pack' where apt works)" >&2
        exit 1
    fi
fi
# NVIDIA's ICD manifest: the usual places, else one written for the driver's library.
if [[ -z "${VK_ICD_FILENAMES:-}${VK_DRIVER_FILES:-}" ]]; then
    for icd in /usr/share/vulkan/icd.d/nvidia_icd.json /etc/vulkan/icd.d/nvidia_icd.json \
        /usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json; do
        if [[ -f "$icd" ]]; then export VK_DRIVER_FILES="$icd"; break; fi
    done
    if [[ -z "${VK_DRIVER_FILES:-}" ]] && ldconfig -p | grep -q libGLX_nvidia.so.0; then
        cat > /tmp/nvidia_icd.json <<'JSON'
{ "file_format_version": "1.0.0",
  "ICD": { "library_path": "libGLX_nvidia.so.0", "api_version": "1.3.0" } }
JSON
        export VK_DRIVER_FILES=/tmp/nvidia_icd.json
    fi
fi
command -v nvidia-smi >/dev/null && nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader

if [[ -x "$PACK/bin/wgsph" ]]; then
    WGSPH="$PACK/bin/wgsph"
    TESTS=("$PACK/bin/gpu_parity")
else
    cargo build --release
    WGSPH=target/release/wgsph
    TESTS=()
fi

echo "== GPU tests"
if [[ ${#TESTS[@]} -gt 0 ]]; then
    for t in "${TESTS[@]}"; do "$t" --test-threads=1; done
else
    cargo test --release --test gpu_parity -- --test-threads=1
fi

echo "== GPU benchmark"
SIZES=${BENCH_SIZES:-100000,1000000,4000000}
STEPS=${BENCH_STEPS:-20}
table=$("$WGSPH" bench double-dam-break --backend gpu --particles "$SIZES" --steps "$STEPS" --warmup 5)
echo "$table"
if [[ -n "$OUT" ]]; then
    mkdir -p "$OUT"
    printf '%s\n' "$table" > "$OUT/gpu-check.md"
fi
