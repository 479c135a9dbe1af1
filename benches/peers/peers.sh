#!/usr/bin/env bash
# wgsph's CPU path against SPlisHSPlasH's IISPH (pysplishsplash from PyPI), side by side on
# the double dam break: same particle radius (0.025 m, 4,732 particles), η, CFL (SPlisHSPlasH's
# cflFactor 1 = wgsph's cfl 0.4 of the spacing), Δt ≤ 5 ms, viscosity 0.01, boundary particles
# (Akinci et al. 2012 there, wgsph's three-layer walls here), SPlisHSPlasH's signed error
# measure for both, and the same number of threads. Prints wall seconds per simulated second,
# iterations and the actual mean compression of both, and the ratio.
#
#   benches/peers/peers.sh [END_TIME=3] [ETA_PERCENT=0.1] [THREADS=2]
#
# Needs python3 with venv and network access to PyPI once (the venv is kept in
# $PEER_VENV, default /tmp/wgsph-peer). On a machine without a display, pysplishsplash's import
# needs libGLdispatch and libGLX preloaded (Debian: libglvnd0, libglx0).
set -euo pipefail
cd "$(dirname "$0")/../.."
END=${1:-3}
ETA=${2:-0.1}
THREADS=${3:-2}
VENV=${PEER_VENV:-/tmp/wgsph-peer}
OUT=${PEER_OUT:-/tmp/wgsph-peer-run}

if ! "$VENV/bin/python" -c 'import pysplishsplash, numpy' 2>/dev/null; then
    python3 -m venv "$VENV"
    "$VENV/bin/pip" install -q pysplishsplash numpy
fi
lib=/usr/lib/x86_64-linux-gnu
export LD_PRELOAD="$lib/libGLdispatch.so.0 $lib/libGLX.so.0"
export OMP_NUM_THREADS=$THREADS RAYON_NUM_THREADS=$THREADS
rm -rf "$OUT" && mkdir -p "$OUT"

peer=$("$VENV/bin/python" benches/peers/splishsplash_iisph.py "$END" "$ETA" "$OUT/splishsplash" | tail -1)
unset LD_PRELOAD

cargo build --release -q
eta_fraction=$(python3 -c "print($ETA / 100)")
sed -e "s/^max_density_error = .*/max_density_error = $eta_fraction\nerror_measure = \"signed\"/" \
    -e "s/^end = .*/end = $END/" -e "s/^fps = .*/fps = 1/" \
    scenes/double-dam-break.toml > "$OUT/double-dam-break.toml"
target/release/wgsph run "$OUT/double-dam-break.toml" --backend cpu --quiet --out "$OUT/wgsph"

python3 - "$peer" "$OUT/wgsph/summary.json" "$THREADS" <<'PY'
import json, sys
peer = json.loads(sys.argv[1])
ours = json.load(open(sys.argv[2]))
w = ours["wall_seconds"] / ours["sim_time"]
rows = [
    ("wgsph (CPU path)", w, ours["steps"], ours["iterations_mean"], ours["iterations_max"], ours["compression_mean"]),
    (peer["peer"], peer["wall_per_sim_second"], peer["steps"], peer["iterations_mean"], peer["iterations_max"], peer["compression_mean"]),
]
print("double dam break, %d particles, %.1f s, %s threads" % (ours["fluid_particles"], ours["sim_time"], sys.argv[3]))
print("| solver | wall s per sim s | steps | iterations mean / max | mean compression (%) |")
print("|---|---:|---:|---:|---:|")
for r in rows:
    print("| %s | %.2f | %d | %.2f / %d | %.4f |" % (r[0], r[1], r[2], r[3], r[4], 100 * r[5]))
print("wgsph is %.2fx as fast per simulated second" % (peer["wall_per_sim_second"] / w))
PY
