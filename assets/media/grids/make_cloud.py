#!/usr/bin/python3
"""A heterogeneous test scene: the Cornell box of assets/media/cornell_fog.gltf with its fog sphere
(centre (0.35, 0.45, 0.3), radius 0.35) filled by a lumpy cloud: cloud.vdb (OpenVDB's writer,
Debian's python3-openvdb; run with /usr/bin/python3) and cornell_cloud.gltf (the fog material's
extras.medium gets "density": {"uri": "cloud.vdb"}; sigma_s 30 so the lumps show).

The density: a sum of five Gaussian lumps at fixed places inside the sphere, times a smooth cut-off
to 0 at the sphere's surface, on a 40^3 lattice of voxel size 0.7 / 39 placed in world units (the
glTF node is the identity).
"""
import json
import math
import os

import pyopenvdb as vdb

here = os.path.dirname(os.path.abspath(__file__))
c = (0.35, 0.45, 0.3)
R = 0.35
n = 40
vs = 2 * R / (n - 1)
lumps = [((0.25, 0.40, 0.30), 0.12, 1.0), ((0.45, 0.55, 0.25), 0.10, 0.8), ((0.35, 0.30, 0.40), 0.08, 1.2),
         ((0.30, 0.62, 0.38), 0.07, 0.7), ((0.48, 0.40, 0.20), 0.06, 1.5)]

g = vdb.FloatGrid()
g.name = "density"
g.transform = vdb.createLinearTransform(voxelSize=vs)
acc = g.getAccessor()
i0 = [int(math.floor((c[k] - R) / vs)) for k in range(3)]
for i in range(i0[0], i0[0] + n + 1):
    for j in range(i0[1], i0[1] + n + 1):
        for k in range(i0[2], i0[2] + n + 1):
            p = (i * vs, j * vs, k * vs)
            r = math.dist(p, c)
            if r >= R:
                continue
            d = sum(a * math.exp(-(math.dist(p, q) / s) ** 2) for q, s, a in lumps)
            d *= min(1.0, (R - r) / (0.15 * R))
            if d > 1e-3:
                acc.setValueOn((i, j, k), d)
vdb.write(os.path.join(here, "cloud.vdb"), grids=[g])

doc = json.load(open(os.path.join(here, "..", "cornell_fog.gltf")))
for m in doc["materials"]:
    if m.get("name") == "fog":
        m["extras"]["medium"]["sigma_s"] = [30.0, 30.0, 30.0]
        m["extras"]["medium"]["sigma_a"] = [0.5, 1.0, 2.0]
        m["extras"]["medium"]["density"] = {"uri": "cloud.vdb", "grid": "density"}
json.dump(doc, open(os.path.join(here, "cornell_cloud.gltf"), "w"))

# A sparse variant for the majorant timings: one small dense lump (amplitude 20, width 0.03) in an
# otherwise empty sphere, where one global majorant is 20 everywhere: cornell_sparse.gltf + sparse.vdb.
s = vdb.FloatGrid()
s.name = "density"
s.transform = vdb.createLinearTransform(voxelSize=vs)
acc = s.getAccessor()
q = (0.3, 0.5, 0.3)
for i in range(i0[0], i0[0] + n + 1):
    for j in range(i0[1], i0[1] + n + 1):
        for k in range(i0[2], i0[2] + n + 1):
            p = (i * vs, j * vs, k * vs)
            if math.dist(p, c) >= R:
                continue
            d = 20.0 * math.exp(-(math.dist(p, q) / 0.03) ** 2)
            if d > 1e-3 or (i, j, k) in ((i0[0] + 1, i0[1] + 1, i0[2] + 1), (i0[0] + n - 1, i0[1] + n - 1, i0[2] + n - 1)):
                acc.setValueOn((i, j, k), d)
vdb.write(os.path.join(here, "sparse.vdb"), grids=[s])
for m in doc["materials"]:
    if m.get("name") == "fog":
        m["extras"]["medium"]["density"] = {"uri": "sparse.vdb", "grid": "density"}
json.dump(doc, open(os.path.join(here, "cornell_sparse.gltf"), "w"))
