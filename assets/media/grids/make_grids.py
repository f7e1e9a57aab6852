#!/usr/bin/python3
"""Test density grids for tests/media_grid.rs, written with OpenVDB's own writer (Debian's
python3-openvdb; run with the system python: /usr/bin/python3 assets/media/grids/make_grids.py).

- constant.vdb   16^3 voxels of density 1 at voxel size 1/16 (index 0..15): a unit-ish cube.
- ramp.vdb       density = i / 31 along x over 32x4x4 voxels (voxel size 1/32): optical depth in
                 closed form (trilinear interpolation of a linear function is exact).
- hot_voxel.vdb  an empty 32^3 region with one voxel of density 1000 (empty space + one hot voxel).
- half.vdb       constant.vdb saved with half floats (saveFloatAsHalf).
- vector.vdb     a Vec3SGrid named "density" (not a float grid: must be refused).
"""
import os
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
