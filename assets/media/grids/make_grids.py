#!/usr/bin/python3
"""Test density grids for tests/media_grid.rs, written with OpenVDB's own writer (Debian's
python3-openvdb; run with the system python: /usr/bin/python3 assets/media/grids/make_grids.py).

- constant.vdb   16^3 voxels of density 1 at voxel size 1/16 (index 0..15): a unit-ish cube.
- ramp.vdb       density = i / 31 along x over 32x4x4 voxels (voxel size 1/32): optical depth in
                 closed form (trilinear interpolation of a linear function is exact).
- hot_voxel.vdb  an empty 32^3 region with one voxel of density 1000 (empty space + one hot voxel).
- half.vdb       constant.vdb saved with half floats (saveFloatAsHalf).
- vector.vdb     a Vec3SGrid named "density" (not a float grid: must be refused).

Each of the following is the ramp under another transform map, or a grid with values outside its
leaves, and oracle.json holds, per file, points (scene = world, the grid under an identity node)
with the density OpenVDB reads there: the file read back with vdb.read, the value the trilinear
interpolation of getValue() (OpenVDB's BoxSampler) gives at the point's index coordinates.
- affine.vdb       the ramp under an AffineMap (rotation about z, non-uniform scale, translation).
- scale.vdb        the ramp under a ScaleMap (non-uniform scale, no translation).
- half_ramp.vdb    the ramp with half floats (values rounded to half precision).
- background.vdb   background 0.25, a 4^3 block of 1 at voxel size 1/8 (inactive voxels in the
                   block's leaf read the background; the medium's mesh is [-0.5, 1]^3 in the test).
- tiles.vdb        a 16^3 region of 2 as active tiles of 8^3 voxels (no leaves), next to an inactive
                   root tile of 0.5 (the 4096^3 region below the origin).
- root_tile.vdb    an active root tile (4096^3 voxels of 1): must be refused as too large.
- multi.vdb        a fluid cache as Blender writes one: float grids "density" (a ramp i+j+k over
                   8^3 voxels at voxel size 0.05) and "flame", and a Vec3 grid "velocity", written
                   velocity first, all with half floats.
"""
import json
import math
import os
import random
import pyopenvdb as vdb

here = os.path.dirname(os.path.abspath(__file__))


def grid(voxel, fill):
    g = vdb.FloatGrid()
    g.name = "density"
    g.transform = vdb.createLinearTransform(voxelSize=voxel)
    acc = g.getAccessor()
    fill(acc)
    return g


def constant(acc):
    for i in range(16):
        for j in range(16):
            for k in range(16):
                acc.setValueOn((i, j, k), 1.0)


def ramp(acc):
    for i in range(32):
        for j in range(4):
            for k in range(4):
                acc.setValueOn((i, j, k), i / 31.0)


def hot(acc):
    # A corner voxel marks the bounds (density 0 but active), the hot voxel in the middle.
    acc.setValueOn((0, 0, 0), 0.0)
    acc.setValueOn((31, 31, 31), 0.0)
    acc.setValueOn((16, 16, 16), 1000.0)


# (OpenVDB simplifies a pure translation or rotation to other maps, so TranslationMap and
# UnitaryMap files are not made here.)
vdb.write(os.path.join(here, "constant.vdb"), grids=[grid(1.0 / 16, constant)])
vdb.write(os.path.join(here, "ramp.vdb"), grids=[grid(1.0 / 32, ramp)])
vdb.write(os.path.join(here, "hot_voxel.vdb"), grids=[grid(1.0 / 32, hot)])
h = grid(1.0 / 16, constant)
h.saveFloatAsHalf = True
vdb.write(os.path.join(here, "half.vdb"), grids=[h])
v = vdb.Vec3SGrid()
v.name = "density"
v.getAccessor().setValueOn((0, 0, 0), (1.0, 1.0, 1.0))
vdb.write(os.path.join(here, "vector.vdb"), grids=[v])


def ramp_grid(transform, half=False):
    g = vdb.FloatGrid()
    g.name = "density"
    g.transform = transform
    ramp(g.getAccessor())
    g.saveFloatAsHalf = half
    return g


def trilinear(acc, q):
    i = [math.floor(c) for c in q]
    f = [c - math.floor(c) for c in q]
    v = 0.0
    for dz in (0, 1):
        for dy in (0, 1):
            for dx in (0, 1):
                w = (f[0] if dx else 1 - f[0]) * (f[1] if dy else 1 - f[1]) * (f[2] if dz else 1 - f[2])
                v += w * acc.getValue((i[0] + dx, i[1] + dy, i[2] + dz))
    return v


def oracle(name, lo, hi, count=100):
    """Points at uniform index coordinates in [lo, hi], with OpenVDB's density there."""
    g = vdb.read(os.path.join(here, name), "density")
    acc = g.getConstAccessor()
    rng = random.Random(name)
    pts = []
    for _ in range(count):
        q = [rng.uniform(a, b) for a, b in zip(lo, hi)]
        w = g.transform.indexToWorld(q)
        pts.append([w[0], w[1], w[2], trilinear(acc, q)])
    return pts


c, s = math.cos(0.5), math.sin(0.5)
affine = vdb.createLinearTransform([[0.03 * c, 0.03 * s, 0, 0], [-0.05 * s, 0.05 * c, 0, 0], [0, 0, 0.04, 0], [0.2, -0.1, 0.3, 1]])
vdb.write(os.path.join(here, "affine.vdb"), grids=[ramp_grid(affine)])
vdb.write(os.path.join(here, "scale.vdb"), grids=[ramp_grid(vdb.createLinearTransform([[0.03, 0, 0, 0], [0, 0.05, 0, 0], [0, 0, 0.04, 0], [0, 0, 0, 1]]))])
vdb.write(os.path.join(here, "half_ramp.vdb"), grids=[ramp_grid(vdb.createLinearTransform(voxelSize=1.0 / 32), half=True)])

b = vdb.FloatGrid(0.25)
b.name = "density"
b.transform = vdb.createLinearTransform(voxelSize=1.0 / 8)
b.fill((0, 0, 0), (3, 3, 3), 1.0, True)
vdb.write(os.path.join(here, "background.vdb"), grids=[b])

t = vdb.FloatGrid()
t.name = "density"
t.transform = vdb.createLinearTransform(voxelSize=1.0 / 16)
t.fill((0, 0, 0), (15, 15, 15), 2.0, True)
t.fill((-4096, -4096, -4096), (-1, -1, -1), 0.5, False)
vdb.write(os.path.join(here, "tiles.vdb"), grids=[t])

r = vdb.FloatGrid()
r.name = "density"
r.fill((0, 0, 0), (4095, 4095, 4095), 1.0, True)
vdb.write(os.path.join(here, "root_tile.vdb"), grids=[r])

md = vdb.FloatGrid()
md.name = "density"
md.transform = vdb.createLinearTransform(voxelSize=0.05)
for i in range(8):
    for j in range(8):
        for k in range(8):
            md.getAccessor().setValueOn((i, j, k), (i + j + k) / 21.0)
mf = vdb.FloatGrid()
mf.name = "flame"
mf.transform = md.transform
mf.getAccessor().setValueOn((1, 1, 1), 2.0)
mv = vdb.Vec3SGrid()
mv.name = "velocity"
mv.transform = md.transform
mv.getAccessor().setValueOn((2, 2, 2), (1.0, 2.0, 3.0))
for g in (md, mf, mv):
    g.saveFloatAsHalf = True
vdb.write(os.path.join(here, "multi.vdb"), grids=[mv, mf, md])

ramp_box = ([0.0, 0.0, 0.0], [31.0, 3.0, 3.0])
points = {
    "affine.vdb": oracle("affine.vdb", *ramp_box),
    "scale.vdb": oracle("scale.vdb", *ramp_box),
    "half_ramp.vdb": oracle("half_ramp.vdb", *ramp_box),
    # The mesh [-0.5, 1]^3 is index [-4, 8]^3: points inside it, off the block too.
    "background.vdb": oracle("background.vdb", [-3.5] * 3, [7.5] * 3),
    # The padded box reaches index -1, inside the root tile: the border reads its 0.5.
    "tiles.vdb": oracle("tiles.vdb", [-1.0] * 3, [16.0] * 3),
    "multi.vdb": oracle("multi.vdb", [-1.0] * 3, [8.0] * 3),
}
with open(os.path.join(here, "oracle.json"), "w") as f:
    json.dump(points, f, indent=0)
    f.write("\n")
