"""Reads a floating mesh body's posed mesh (bodies/NAME_NNNNN.obj) with meshio and checks that
it is the body: its triangles enclose the body's volume, and their solid's centroid is where
bodies.csv puts the body's centre of mass.

usage: check_body_obj.py OBJ VOLUME CX CY CZ
"""
import sys

import meshio
import numpy as np

path, volume = sys.argv[1], float(sys.argv[2])
centre = np.array([float(v) for v in sys.argv[3:6]])
mesh = meshio.read(path)
tri = np.concatenate([c.data for c in mesh.cells if c.type == "triangle"])
a, b, c = (mesh.points[tri[:, k]] for k in range(3))
v = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0
got = v.sum()
centroid = (v[:, None] * (a + b + c) / 4.0).sum(axis=0) / got
assert abs(got / volume - 1.0) < 1e-9, (got, volume)
assert np.linalg.norm(centroid - centre) < 1e-6, (centroid, centre)
print("meshio %s reads %s: %d triangles, volume %.6e m³, centroid %s"
      % (meshio.__version__, path, len(tri), got, centroid))
