#!/usr/bin/env bash
# wgsph's CPU path against SPlisHSPlasH's IISPH or DFSPH (pysplishsplash from PyPI), side by
# side on the double dam break (r = 0.025 m, 4,732 particles) or SPlisHSPlasH's DamBreakModel
# (r = 0.015 m, 32,768 particles, benches/peers/dam-break-model.toml): same particle radius, η,
# CFL (SPlisHSPlasH's cflFactor 1 = wgsph's cfl 0.4 of the spacing), Δt ≤ 5 ms, viscosity
# 0.01, boundary particles (Akinci et al. 2012 there, wgsph's three-layer walls here),
# SPlisHSPlasH's signed error measure for both, and the same number of threads. The two run
# ROUNDS times, alternated. Prints wall seconds per simulated second, iterations and the actual
# mean compression of both, and the ratio of each round.
#
#   benches/peers/peers.sh [END_TIME=3] [ETA_PERCENT=0.1] [THREADS=2] [SCENE=double-dam-break]
#                          [METHOD=iisph] [ROUNDS=1]
#
# Needs python3 with venv and network access to PyPI once (the venv is kept in
# $PEER_VENV, default /tmp/wgsph-peer). On a machine without a display, pysplishsplash's import
# needs libGLdispatch and libGLX preloaded (Debian: libglvnd0, libglx0).
set -euo pipefail
cd "$(dirname "$0")/../.."
END=${1:-3}
ETA=${2:-0.1}
THREADS=${3:-2}
SCENE=${4:-double-dam-break}
METHOD=${5:-iisph}
ROUNDS=${6:-1}
case $SCENE in
    double-dam-break) scene_file=scenes/double-dam-break.toml ;;
    dam-break-model) scene_file=benches/peers/dam-break-model.toml ;;
    *) echo "unknown scene '$SCENE': double-dam-break or dam-break-model" >&2; exit 2 ;;
esac
VENV=${PEER_VENV:-/tmp/wgsph-peer}
OUT=${PEER_OUT:-/tmp/wgsph-peer-run}

lib=/usr/lib/x86_64-linux-gnu
preload="$lib/libGLdispatch.so.0 $lib/libGLX.so.0"
if ! LD_PRELOAD=$preload "$VENV/bin/python" -c 'import pysplishsplash, numpy' 2>/dev/null; then
    python3 -m venv "$VENV"
    "$VENV/bin/pip" install -q pysplishsplash numpy
fi
export OMP_NUM_THREADS=$THREADS RAYON_NUM_THREADS=$THREADS
rm -rf "$OUT" && mkdir -p "$OUT"

cargo build --release -q
eta_fraction=$(python3 -c "print($ETA / 100)")
sed -e "s/^max_density_error = .*/max_density_error = $eta_fraction\nerror_measure = \"signed\"/" \
    -e "s/^end = .*/end = $END/" -e "s/^fps = .*/fps = 1/" \
    "$scene_file" > "$OUT/scene.toml"

for round in $(seq "$ROUNDS"); do
    peer=$(LD_PRELOAD=$preload "$VENV/bin/python" \
        benches/peers/splishsplash.py "$END" "$ETA" "$OUT/splishsplash" "$SCENE" "$METHOD" | tail -1)
    target/release/wgsph run "$OUT/scene.toml" --backend cpu --quiet --overwrite --out "$OUT/wgsph"
    python3 - "$peer" "$OUT/wgsph/summary.json" "$THREADS" "$round" <<'PY'
import json, sys
peer = json.loads(sys.argv[1])
ours = json.load(open(sys.argv[2]))
w = ours["wall_seconds"] / ours["sim_time"]
rows = [
    ("wgsph (CPU path)", ours["fluid_particles"], w, ours["steps"], ours["iterations_mean"], ours["iterations_max"], ours["compression_mean"]),
    (peer["peer"], peer["fluid_particles"], peer["wall_per_sim_second"], peer["steps"], peer["iterations_mean"], peer["iterations_max"], peer["compression_mean"]),
]
print("round %s: %.1f s simulated, %s threads" % (sys.argv[4], ours["sim_time"], sys.argv[3]))
print("| solver | fluid particles | wall s per sim s | steps | iterations mean / max | mean compression (%) |")
print("|---|---:|---:|---:|---:|---:|")
for r in rows:
    print("| %s | %d | %.2f | %d | %.2f / %d | %.4f |" % (r[0], r[1], r[2], r[3], r[4], r[5], 100 * r[6]))
print("wgsph is %.2fx as fast per simulated second" % (peer["wall_per_sim_second"] / w))
PY
done
