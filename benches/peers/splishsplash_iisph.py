"""Runs SPlisHSPlasH's IISPH (the pysplishsplash package from PyPI) on wgsph's double-dam-break
preset, with the same particle radius, η, CFL, Δt cap, viscosity and Akinci boundary particles,
and prints one JSON line: wall seconds per simulated second, steps, iterations mean / max and
the fluid's density error, measured like wgsph's (mean of max(ρ/ρ0 − 1, 0) after each step).

usage: splishsplash_iisph.py END_TIME ETA_PERCENT OUT_DIR   (see peers.sh)
"""
import json
import os
import sys
import time

import numpy as np
import pysplishsplash as sph

end, eta_percent, out = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
os.makedirs(out, exist_ok=True)
exe_dir = os.path.dirname(sys.executable)
box = os.path.join(exe_dir, "data", "models", "UnitBox.obj")
scene = {
    "Configuration": {
        "particleRadius": 0.025,
        "simulationMethod": 3,  # IISPH
        "gravitation": [0, -9.81, 0],
        "cflMethod": 1,  # standard CFL: Δt = cflFactor · 0.4 · 2r / max|v|
        "cflFactor": 1,
        "cflMaxTimeStepSize": 0.005,
        "boundaryHandlingMethod": 0,  # Akinci et al. 2012 boundary particles
        "enablePartioExport": False,
        "enableVTKExport": False,
        "stopAt": end,
        # Method parameters live in a block named after the method (as "DFSPH" in the
        # shipped scenes); maxError is in per cent.
        "IISPH": {"minIterations": 2, "maxIterations": 100, "maxError": eta_percent},
    },
    "Materials": [
        {
            "id": "Fluid",
            "density0": 1000,
            "viscosityMethod": 1,  # standard SPH viscosity
            "Standard viscosity": {"viscosity": 0.01},
        }
    ],
    # The 3.1 m box [0, 3.1]³ of wgsph's preset: the unit box centred at 1.55.
    "RigidBodies": [
        {
            "geometryFile": box,
            "translation": [1.55, 1.55, 1.55],
            "rotationAxis": [1, 0, 0],
            "rotationAngle": 0,
            "scale": [3.1, 3.1, 3.1],
            "isDynamic": False,
            "isWall": True,
            "mapInvert": True,
            "mapThickness": 0.0,
            "mapResolution": [25, 25, 25],
        }
    ],
    # SPlisHSPlasH fills a block with one particle fewer per axis than (end − start) / 2r, so
    # each block is one spacing longer than wgsph's: 13 × 14 × 13 particles each, 4,732 in all.
    "FluidBlocks": [
        {"denseMode": 0, "start": [0.05, 0.0, 0.05], "end": [0.75, 0.75, 0.75]},
        {"denseMode": 0, "start": [2.4, 0.0, 2.4], "end": [3.1, 0.75, 3.1]},
    ],
}
path = os.path.join(out, "DoubleDamBreakIISPH.json")
with open(path, "w") as f:
    json.dump(scene, f, indent=1)

base = sph.Exec.SimulatorBase()
base.init(["splash", "--no-gui", "--no-initial-pause", "--no-cache", "--output-dir", out, path], "wgsph peer")
iterations, errors = [], []
timing = {"excluded": 0.0}


def after_step():
    sim = sph.Simulation.getCurrent()
    iterations.append(sim.getTimeStep().getValueInt(sph.TimeStepIISPH.SOLVER_ITERATIONS))
    # Untimed: read the densities once in ten steps for the error.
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
n = 4732
steps = len(iterations)
print(json.dumps({
    "peer": "SPlisHSPlasH %s IISPH" % getattr(sph, "__version__", "2.19"),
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
