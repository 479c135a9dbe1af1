"""Reads wgsph frames with third-party readers (meshio for legacy VTK, plyfile for PLY) and
compares them with what the simulator held (a raw little-endian float32 reference: per particle
x y z vx vy vz density pressure, in id order).

usage: check_frames.py FRAMES_DIR FRAME_INDEX REFERENCE.bin N
"""
import json
import os
import sys

import meshio
import numpy as np
import plyfile

frames, index, ref_path, n = sys.argv[1], int(sys.argv[2]), sys.argv[3], int(sys.argv[4])
ref = np.fromfile(ref_path, dtype="<f4").reshape(n, 8)
name = "frame_%05d" % index

mesh = meshio.read(os.path.join(frames, name + ".vtk"))
assert mesh.points.shape == (n, 3), mesh.points.shape
np.testing.assert_array_equal(mesh.points.astype(np.float32), ref[:, 0:3])
cells = sum(len(c.data) for c in mesh.cells if c.type == "vertex")
assert cells == n, "one vertex cell per particle, got %d" % cells
np.testing.assert_array_equal(mesh.point_data["velocity"].astype(np.float32), ref[:, 3:6])
np.testing.assert_array_equal(mesh.point_data["density"].astype(np.float32).ravel(), ref[:, 6])
np.testing.assert_array_equal(mesh.point_data["pressure"].astype(np.float32).ravel(), ref[:, 7])
np.testing.assert_array_equal(mesh.point_data["id"].ravel(), np.arange(n))

ply = plyfile.PlyData.read(os.path.join(frames, name + ".ply"))
v = ply["vertex"]
assert v.count == n, v.count
for k, field in enumerate(["x", "y", "z", "vx", "vy", "vz", "density", "pressure"]):
    np.testing.assert_array_equal(np.asarray(v[field], dtype=np.float32), ref[:, k])
np.testing.assert_array_equal(np.asarray(v["id"]), np.arange(n))

with open(os.path.join(frames, "frames.vtk.series")) as f:
    series = json.load(f)
names = [e["name"] for e in series["files"]]
assert names == ["frame_%05d.vtk" % k for k in range(index + 1)], names
times = [e["time"] for e in series["files"]]
assert times == sorted(times)
print("readers agree: meshio %s and plyfile read %d particles, %d series entries"
      % (meshio.__version__, n, len(names)))
