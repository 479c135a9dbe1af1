#!/usr/bin/env bash
# GPU check for a machine with an NVIDIA GPU (e.g. an H100 with no network and perhaps no
# system Vulkan loader): runs the GPU tests and prints a benchmark table, in one call of
# under 10 minutes.
#
#   scripts/gpu-check.sh pack   on a build machine: builds the release binary and the GPU test
#                               executables, strips them, and downloads the Debian packages of
#                               the Vulkan loader and the GL dispatch libraries it needs into
#                               .gpu-check/ (ignored by git; carry it).
#   scripts/gpu-check.sh [OUT]  on the GPU machine: unpacks the loader into / where the system
#                               has none, runs the GPU tests with WGSPH_REQUIRE_GPU=1, then
#                               `wgsph bench` even if a test failed. Everything goes to stdout
#                               and, with OUT, to OUT/gpu-check.log, the table to OUT/gpu-check.md.
#                               It stops the benchmark after BENCH_LIMIT seconds (default 300),
#                               so the whole check stays under 8 minutes.
#
# Without .gpu-check/bin it builds with cargo (needs the crates: network or a vendored copy).
# Environment: BENCH_SIZES (fluid particle counts, default 100000,1000000,4000000),
# BENCH_STEPS (default 20), CPU_THREADS (the CPU path's thread counts, default 1 2 4 8 16).
set -euo pipefail
cd "$(dirname "$0")/.."
PACK=.gpu-check

if [[ "${1:-}" == "pack" ]]; then
    mkdir -p "$PACK/bin" "$PACK/deb"
    cargo build --release
    cp target/release/wgsph "$PACK/bin/"
    # The test executables that need an adapter.
    for t in gpu_parity; do
        # The test harness itself (not the wgsph binary cargo also builds for the tests).
        exe=$(cargo test --release --no-run --test "$t" --message-format=json 2>/dev/null |
            T="$t" python3 -c 'import json,os,sys
for l in sys.stdin:
    m=json.loads(l)
    if (m.get("reason")=="compiler-artifact" and m.get("executable")
            and m["target"]["name"]==os.environ["T"] and m["profile"]["test"]):
        print(m["executable"])' | tail -1)
        cp "$exe" "$PACK/bin/$t"
    done
    strip "$PACK"/bin/* || true
    # amd64 packages whatever this machine is, from their own package lists.
    o='-oAPT::Architecture=amd64 -oAPT::Architectures=amd64 -oDir::State::Lists=/tmp/amd64'
    mkdir -p /tmp/amd64/partial
    # shellcheck disable=SC2086
    { apt-get $o update -qq &&
        (cd "$PACK/deb" && apt-get $o download libvulkan1 libglvnd0 libglx0 libegl1 libgl1 libopengl0); } ||
        echo "note: could not download the loader packages; the GPU machine must have a Vulkan loader"
    grep -qx "/$PACK/" .git/info/exclude 2>/dev/null || echo "/$PACK/" >> .git/info/exclude
    du -sh "$PACK"
    exit 0
fi

OUT=${1:-}
if [[ -n "$OUT" ]]; then
    mkdir -p "$OUT"
    exec > >(tee "$OUT/gpu-check.log") 2>&1
fi
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp}
export WGSPH_REQUIRE_GPU=1
export WGPU_BACKEND=${WGPU_BACKEND:-vulkan}
export VK_LOADER_DEBUG=${VK_LOADER_DEBUG:-error,warn}

# Vulkan loader: the system's, else the one unpacked into / from the brought .deb files.
if ! ldconfig -p 2>/dev/null | grep -q 'libvulkan.so.1'; then
    debs=("$PACK"/deb/*.deb)
    if [[ -e "${debs[0]}" ]]; then
        for f in "${debs[@]}"; do dpkg -x "$f" /; done
        ldconfig
        echo "Vulkan loader: unpacked ${#debs[@]} packages into /"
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
tests_ok=1
if [[ ${#TESTS[@]} -gt 0 ]]; then
    for t in "${TESTS[@]}"; do "$t" --test-threads=1 || tests_ok=0; done
else
    cargo test --release --test gpu_parity -- --test-threads=1 || tests_ok=0
fi
[[ $tests_ok == 1 ]] || echo "== GPU tests FAILED (the benchmark runs anyway)"

echo "== GPU benchmark"
SIZES=${BENCH_SIZES:-100000,1000000,4000000}
STEPS=${BENCH_STEPS:-20}
bench_ok=1
table=$(timeout "${BENCH_LIMIT:-300}" "$WGSPH" bench double-dam-break --backend gpu \
    --particles "$SIZES" --steps "$STEPS" --warmup 5) || bench_ok=0
echo "$table"
[[ $bench_ok == 1 ]] || echo "== GPU benchmark FAILED or ran past BENCH_LIMIT"

# The CPU path's thread scaling on the same machine, on SPlisHSPlasH's DamBreakModel (32,768
# particles): one line per thread count (CPU_THREADS, default 1 2 4 8 16, capped at the cores).
echo "== CPU threads"
cpu_table="| threads | ms/step | particle-steps/s |"$'\n'"|---:|---:|---:|"
for t in ${CPU_THREADS:-1 2 4 8 16}; do
    (( t <= $(nproc) )) || continue
    row=$(RAYON_NUM_THREADS=$t timeout 60 "$WGSPH" bench benches/peers/dam-break-model.toml \
        --backend cpu --steps 10 --from 0.3 | grep '^| cpu' |
        awk -F'|' -v t="$t" '{gsub(/ /, "", $6); gsub(/ /, "", $9); print "| " t " | " $6 " | " $9 " |"}') ||
        row="| $t | failed | |"
    cpu_table+=$'\n'"$row"
done
echo "$cpu_table"
if [[ -n "$OUT" ]]; then
    printf '%s\n\n%s\n' "$table" "$cpu_table" > "$OUT/gpu-check.md"
fi
[[ $tests_ok == 1 && $bench_ok == 1 ]]
