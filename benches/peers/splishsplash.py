"""Runs SPlisHSPlasH's IISPH or DFSPH (the pysplishsplash package from PyPI) on one of two
scenes that wgsph runs too, with the same particle radius, η, CFL, Δt cap, viscosity and Akinci
boundary particles, and prints one JSON line: wall seconds per simulated second, steps,
iterations mean / max and the fluid's density error, measured like wgsph's (mean of
max(ρ/ρ0 − 1, 0) after each step).

usage: splishsplash.py END_TIME ETA_PERCENT OUT_DIR [SCENE [METHOD]]   (see peers.sh)
  SCENE: double-dam-break (wgsph's preset, the default) or dam-break-model (SPlisHSPlasH's
         DamBreakModel at r = 0.015 m, 32,768 particles: benches/peers/dam-break-model.toml)
  METHOD: iisph (the default) or dfsph
"""
import json
import os
import sys
import time

import numpy as np
import pysplishsplash as sph

end, eta_percent, out = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
scene_name = sys.argv[4] if len(sys.argv) > 4 else "double-dam-break"
method = sys.argv[5] if len(sys.argv) > 5 else "iisph"
os.makedirs(out, exist_ok=True)
exe_dir = os.path.dirname(sys.executable)
box = os.path.join(exe_dir, "data", "models", "UnitBox.obj")
if scene_name == "double-dam-break":
    radius = 0.025
    # The 3.1 m box [0, 3.1]³ of wgsph's preset: the unit box centred at 1.55.
    walls = ([1.55, 1.55, 1.55], [3.1, 3.1, 3.1], [25, 25, 25])
    # SPlisHSPlasH fills a block with one particle fewer per axis than (end − start) / 2r, so
    # each block is one spacing longer than wgsph's: 13 × 14 × 13 particles each, 4,732 in all.
    blocks = [
        {"denseMode": 0, "start": [0.05, 0.0, 0.05], "end": [0.75, 0.75, 0.75]},
        {"denseMode": 0, "start": [2.4, 0.0, 2.4], "end": [3.1, 0.75, 3.1]},
    ]
elif scene_name == "dam-break-model":
    # SPlisHSPlasH's DamBreakModel (data/Scenes/DamBreakModel.json): a 1 m block 5 cm from the
    # walls of a 4 × 3 × 1.5 m box, moved by (2, 0, 0.75) so the box starts at the origin as
    # wgsph's domain does, at r = 0.015 instead of 0.025. The block is one spacing longer
    # than wgsph's (see above): 32 particles per axis on both, 32,768 in all.
    radius = 0.015
    walls = ([2.0, 1.5, 0.75], [4.0, 3.0, 1.5], [40, 30, 15])
    blocks = [{"denseMode": 0, "start": [0.05, 0.05, 0.25], "end": [1.045, 1.045, 1.245]}]
else:
    sys.exit("unknown scene %r: double-dam-break or dam-break-model" % scene_name)
methods = {"iisph": (3, "IISPH"), "dfsph": (4, "DFSPH")}
if method not in methods:
    sys.exit("unknown method %r: iisph or dfsph" % method)
method_id, method_block = methods[method]
scene = {
    "Configuration": {
        "particleRadius": radius,
        "simulationMethod": method_id,
        "gravitation": [0, -9.81, 0],
        "cflMethod": 1,  # standard CFL: Δt = cflFactor · 0.4 · 2r / max|v|
        "cflFactor": 1,
        "cflMaxTimeStepSize": 0.005,
        "boundaryHandlingMethod": 0,  # Akinci et al. 2012 boundary particles
        "enablePartioExport": False,
        "enableVTKExport": False,
        "stopAt": end,
        # Method parameters live in a block named after the method (as "DFSPH" in the
        # shipped scenes); maxError is in per cent. DFSPH's divergence solve keeps its
        # default (maxErrorV 0.1 %).
        method_block: {"minIterations": 2, "maxIterations": 100, "maxError": eta_percent},
    },
    "Materials": [
        {
            "id": "Fluid",
            "density0": 1000,
            "viscosityMethod": 1,  # standard SPH viscosity
            "Standard viscosity": {"viscosity": 0.01},
        }
    ],
    "RigidBodies": [
        {
            "geometryFile": box,
            "translation": walls[0],
            "rotationAxis": [1, 0, 0],
            "rotationAngle": 0,
            "scale": walls[1],
            "isDynamic": False,
            "isWall": True,
            "mapInvert": True,
            "mapThickness": 0.0,
            "mapResolution": walls[2],
        }
    ],
    "FluidBlocks": blocks,
}
path = os.path.join(out, "%s-%s.json" % (scene_name, method))
with open(path, "w") as f:
    json.dump(scene, f, indent=1)

base = sph.Exec.SimulatorBase()
base.init(["splash", "--no-gui", "--no-initial-pause", "--no-cache", "--output-dir", out, path], "wgsph peer")
iterations, errors = [], []
timing = {"excluded": 0.0}
counts = {"fluid": 0}


def after_step():
    sim = sph.Simulation.getCurrent()
    # The parameter ids are set when the method initialises, so they are read here.
    method_class = sph.TimeStepIISPH if method == "iisph" else sph.TimeStepDFSPH
    iterations.append(sim.getTimeStep().getValueInt(method_class.SOLVER_ITERATIONS))
    # Untimed: read the densities once in ten steps for the error.
    counts["fluid"] = sim.getFluidModel(0).numActiveParticles()
    if len(iterations) % 10 == 0:
        t0 = time.perf_counter()
        fluid = sim.getFluidModel(0)
        rho0 = fluid.getDensity0()
        rho = np.array([fluid.getDensity(i) for i in range(fluid.numActiveParticles())])
        errors.append(float(np.mean(np.maximum(rho / rho0 - 1.0, 0.0))))
        timing["excluded"] += time.perf_counter() - t0


base.setTimeStepCB(after_step)
start = time.perf_counter()
base.run()
wall = time.perf_counter() - start - timing["excluded"]
sim_time = sph.TimeManager.getCurrent().getTime() if sph.TimeManager.hasCurrent() else end
n = counts["fluid"]
steps = len(iterations)
print(json.dumps({
    "peer": "SPlisHSPlasH %s %s" % (getattr(sph, "__version__", "2.19"), method_block),
    "fluid_particles": n,
    "steps": steps,
    "sim_time": sim_time,
    "wall_seconds": wall,
    "wall_per_sim_second": wall / sim_time,
    "iterations_mean": float(np.mean(iterations)),
    "iterations_max": int(np.max(iterations)),
    "compression_mean": float(np.mean(errors)) if errors else None,
    "threads": os.environ.get("OMP_NUM_THREADS"),
}))
