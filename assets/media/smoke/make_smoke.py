#!/usr/bin/python3
"""A heterogeneous smoke in the Cornell box, for density grids (README "Participating media").

Writes (run with the *system* python, which has Debian's pyopenvdb 10.0.1):
  assets/media/smoke/smoke.vdb          a real OpenVDB FloatGrid "density": procedural fBm smoke inside a
                                        ball, with empty holes, written by pyopenvdb (48^3 voxel domain);
  assets/media/smoke/cornell_smoke.gltf the default Cornell box (assets/cornell/cornell.gltf) with a unit
                                        cube [-0.5, 0.5]^3 as an invisible, index-matched boundary
                                        (KHR_materials_transmission 1, KHR_materials_ior 1, white) whose
                                        material has extras.medium = MEDIUM with
                                        density {"uri": "smoke.vdb", "grid": "density"}, placed by the
                                        node transform N = T R S below (rotation about a tilted axis and a
                                        non-uniform scale, so the grid convention is exercised).

Placement follows the shared convention (the lead's grid convention): a scene point x has grid index
point ijk = vdb_index_from_world(N^-1 x); voxel (i, j, k)'s value sits at index point (i, j, k) and is
interpolated trilinearly (openvdb BoxSampler); inactive voxels are the background 0. The grid's own
transform is a uniform scale + translation (OpenVDB's UniformScaleTranslateMap, what Blender/Houdini
write), with a voxel-index origin that is not 0 (INDEX_ORIGIN), so index != local position.

With --render SPP it also renders the Mitsuba 3 volpath reference: it reads smoke.vdb back, copies the
active bounding box [imin, imax] padded by one zero voxel per side into a dense array and runs
render_smoke_ref.py in the Mitsuba venv (which cannot import pyopenvdb), handing it the array, the
gridvolume's to_world and probe points with their BoxSampler values from the VDB (see that script).

Usage (repository root):
    /usr/bin/python3 assets/media/smoke/make_smoke.py                 # the .vdb and the glTF
    /usr/bin/python3 assets/media/smoke/make_smoke.py --render 4096   # + refs/cornell_smoke* (as committed; ~1 min)
    (add --constant-check 512 to rerun the coefficient check against a homogeneous medium)
(Each run writes a new file UUID into smoke.vdb's header: the bytes change, the grid does not.)
"""

import argparse
import base64
import json
import math
import os
import struct
import subprocess
import sys
import tempfile

import numpy as np
import pyopenvdb as vdb

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", "..", ".."))
MITSUBA_PYTHON = os.environ.get("MITSUBA_PYTHON", os.path.expanduser("~/.cache/mitsuba-peer/venv/bin/python"))

MEDIUM = {"sigma_a": [1.0, 2.0, 3.0], "sigma_s": [14.0, 14.0, 14.0], "phase": {"type": "hg", "g": 0.4},
          "density": {"uri": "smoke.vdb", "grid": "density"}}
# The boundary node: glTF TRS, N = T * R * S (R a unit quaternion x, y, z, w).
AXIS, ANGLE_DEG = (0.15, 1.0, 0.1), 35.0
_h = math.sin(math.radians(ANGLE_DEG) / 2) / math.sqrt(sum(a * a for a in AXIS))
ROTATION = [AXIS[0] * _h, AXIS[1] * _h, AXIS[2] * _h, math.cos(math.radians(ANGLE_DEG) / 2)]
TRANSLATION = [0.1, 0.5, 0.15]
SCALE = [0.6, 0.4, 0.55]
# The grid: DIM^3 voxels covering the unit cube of the boundary's local frame, voxel (i, j, k) at local
# ((i, j, k) - INDEX_ORIGIN + 0.5) / DIM - 0.5.
DIM = 48
INDEX_ORIGIN = (10, -5, 3)
SEED = 7


def quat_to_mat3(q):
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def node_matrix():
    """N (column-vector convention, 4x4): glTF's T * R * S."""
    m = np.eye(4)
    m[:3, :3] = quat_to_mat3(ROTATION) @ np.diag(SCALE)
    m[:3, 3] = TRANSLATION
    return m


def value_noise(p, rng_table):
    """Trilinear value noise with smoothstep weights on the integer lattice (table of 256^... hashed)."""
    i = np.floor(p).astype(np.int64)
    f = p - i
    w = f * f * (3 - 2 * f)
    perm, vals = rng_table

    def h(ix, iy, iz):
        return vals[perm[(perm[(perm[ix & 255] + iy) & 255] + iz) & 255]]

    out = 0.0
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                wx = w[..., 0] if dx else 1 - w[..., 0]
                wy = w[..., 1] if dy else 1 - w[..., 1]
                wz = w[..., 2] if dz else 1 - w[..., 2]
                out = out + wx * wy * wz * h(i[..., 0] + dx, i[..., 1] + dy, i[..., 2] + dz)
    return out


def smoke_density(local):
    """Density at local points (..., 3) of the unit cube: fBm (5 octaves) thresholded, so that it has
    empty holes, inside a ball of radius 0.45 with a soft edge; in [0, 1]."""
    rng = np.random.default_rng(SEED)
    table = (rng.permutation(256), rng.random(256))
    f, amp, total, norm = 3.0, 1.0, 0.0, 0.0
    for _ in range(5):
        total = total + amp * value_noise(local * f + 17.0, table)
        norm += amp
        f *= 2.0
        amp *= 0.5
    n = total / norm
    r = np.linalg.norm(local, axis=-1)
    ball = np.clip((0.45 - r) / 0.1, 0.0, 1.0)
    return np.clip((n - 0.38) * 3.5, 0.0, 1.0) * ball


def write_vdb(path):
    ii = np.arange(DIM)
    idx = np.stack(np.meshgrid(ii, ii, ii, indexing="ij"), axis=-1)  # [i][j][k] -> (i, j, k) - origin
    local = (idx + 0.5) / DIM - 0.5
    dens = smoke_density(local).astype(np.float32)
    dens[dens < 1e-4] = 0.0
    grid = vdb.FloatGrid(background=0.0)
    grid.name = "density"
    # index -> local: x = i / DIM + (0.5 - origin) / DIM - 0.5, a uniform scale then a translation.
    grid.transform = vdb.createLinearTransform(voxelSize=1.0 / DIM)
    grid.transform.translate(tuple((0.5 - o) / DIM - 0.5 for o in INDEX_ORIGIN))
    # Zero voxels stay inactive (background): the empty regions cost nothing.
    grid.copyFromArray(dens, ijk=INDEX_ORIGIN, tolerance=0.0)
    grid.prune()
    vdb.write(path, grids=[grid])
    back = vdb.read(path, "density")
    # The index -> local map is the intended one (checked through the file's transform).
    for ijk in ((INDEX_ORIGIN[0], INDEX_ORIGIN[1], INDEX_ORIGIN[2]), (30, 7, 40)):
        want = (np.array(ijk) - INDEX_ORIGIN + 0.5) / DIM - 0.5
        assert np.allclose(back.transform.indexToWorld(ijk), want, atol=1e-6), (ijk, back.transform.indexToWorld(ijk))
    lo, hi = back.evalActiveVoxelBoundingBox()
    print(f"wrote {path}: {os.path.getsize(path)} bytes, {back.activeVoxelCount()} active voxels of {DIM ** 3}, "
          f"active bbox {lo}..{hi}, max {dens.max():.3f}, mean over the domain {dens.mean():.4f}")
    assert os.path.getsize(path) < 1 << 20
    return back


def cube():
    """The unit cube [-0.5, 0.5]^3, 12 triangles counter-clockwise seen from outside."""
    tris = []
    for axis in range(3):
        for s in (-0.5, 0.5):
            u, v = (axis + 1) % 3, (axis + 2) % 3
            quad = []
            for a, b in ((-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)):
                p = [0.0] * 3
                p[axis], p[u], p[v] = s, a, b
                quad.append(p)
            if s < 0:
                quad.reverse()  # (u x v = +axis): flip for the negative face
            tris += [(quad[0], quad[1], quad[2]), (quad[0], quad[2], quad[3])]
    return tris


def make_gltf(path):
    g = json.load(open(os.path.join(ROOT, "assets", "cornell", "cornell.gltf")))
    n = node_matrix()
    corners = np.array([[x, y, z, 1] for x in (-.5, .5) for y in (-.5, .5) for z in (-.5, .5)]) @ n.T
    lo, hi = corners[:, :3].min(0), corners[:, :3].max(0)
    # Clear of both boxes, the walls and the light (bounds of the placed cube against theirs).
    for mesh_name in ("small-box", "large-box", "light"):
        (node,) = [x for x in g["nodes"] if x.get("name") == mesh_name]
        acc = g["accessors"][g["meshes"][node["mesh"]]["primitives"][0]["attributes"]["POSITION"]]
        assert any(hi[k] < acc["min"][k] - 0.02 or lo[k] > acc["max"][k] + 0.02 for k in range(3)), mesh_name
    assert (np.abs(lo) < 0.98).all() and (np.abs(hi) < 0.98).all(), (lo, hi)
    tris = cube()
    pts = [p for t in tris for p in t]
    data = b"".join(struct.pack("<3f", *p) for p in pts)
    g["buffers"].append({"byteLength": len(data),
                         "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode()})
    g["bufferViews"].append({"buffer": len(g["buffers"]) - 1, "byteOffset": 0, "byteLength": len(data),
                             "target": 34962})
    g["accessors"].append({"bufferView": len(g["bufferViews"]) - 1, "componentType": 5126, "count": len(pts),
                           "type": "VEC3", "min": [-0.5] * 3, "max": [0.5] * 3})
    g["materials"].append({
        "name": "smoke", "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0.0,
                                                  "roughnessFactor": 0.0},
        "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0},
                       "KHR_materials_ior": {"ior": 1.0}},
        "extras": {"medium": MEDIUM}})
    g["meshes"].append({"name": "smoke-box", "primitives": [{"attributes": {"POSITION": len(g["accessors"]) - 1},
                                                             "material": len(g["materials"]) - 1}]})
    g["nodes"].append({"name": "smoke-box", "mesh": len(g["meshes"]) - 1, "translation": TRANSLATION,
                       "rotation": ROTATION, "scale": SCALE})
    g["scenes"][0]["nodes"].append(len(g["nodes"]) - 1)
    g["extensionsUsed"] = sorted(set(g["extensionsUsed"]) | {"KHR_materials_transmission", "KHR_materials_ior"})
    g["asset"]["generator"] = "assets/media/smoke/make_smoke.py"
    with open(path, "w") as f:
        json.dump(g, f, indent=1)
    print(f"wrote {path}: unit-cube boundary, N = T{TRANSLATION} R{[round(q, 6) for q in ROTATION]} S{SCALE}, "
          f"world bounds {lo.round(3)}..{hi.round(3)}, medium {MEDIUM}")


def box_sample(acc, p):
    """openvdb BoxSampler at index point p: trilinear in the 8 surrounding voxels (accessor values,
    inactive ones the background)."""
    i0 = np.floor(p).astype(int)
    f = p - i0
    v = 0.0
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                w = (f[0] if dx else 1 - f[0]) * (f[1] if dy else 1 - f[1]) * (f[2] if dz else 1 - f[2])
                v += w * acc.getValue((int(i0[0] + dx), int(i0[1] + dy), int(i0[2] + dz)))
    return v


def export_for_mitsuba(grid, out_dir):
    """The padded dense array, the gridvolume's to_world (the convention's formula) and probe points."""
    lo, hi = (np.array(x) for x in grid.evalActiveVoxelBoundingBox())
    n = hi - lo + 3
    dense = np.zeros(tuple(n), dtype=np.float32)  # [i][j][k] over lo - 1 .. hi + 1
    grid.copyToArray(dense, ijk=tuple(int(x) for x in lo - 1))
    # The grid's index -> (its) world affine map, read off the file's transform.
    o = np.array(grid.transform.indexToWorld((0, 0, 0)))
    xf = np.eye(4)
    for k in range(3):
        e = [0, 0, 0]
        e[k] = 1
        xf[:3, k] = np.array(grid.transform.indexToWorld(tuple(e))) - o
    xf[:3, 3] = o
    t = np.eye(4)
    t[:3, 3] = lo - 1 - 0.5
    to_world = node_matrix() @ xf @ t @ np.diag([n[0], n[1], n[2], 1.0])
    # Probe points: random scene points inside the boundary, their density by BoxSampler from the VDB.
    rng = np.random.default_rng(1)
    nm = node_matrix()
    local = rng.uniform(-0.5, 0.5, size=(4000, 3))
    world = local @ nm[:3, :3].T + nm[:3, 3]
    acc = grid.getConstAccessor()
    values = []
    for x in world:
        lp = np.linalg.solve(nm, np.append(x, 1.0))[:3]  # N^-1 x
        values.append(box_sample(acc, np.array(grid.transform.worldToIndex(tuple(lp)))))
    values = np.array(values)
    print(f"probes: {len(values)} points, {np.count_nonzero(values)} with density > 0, max {values.max():.3f}")
    np.save(os.path.join(out_dir, "dense_ijk.npy"), dense)
    json.dump({"to_world": to_world.tolist(), "node_matrix": node_matrix().tolist(), "bbox": [lo.tolist(), hi.tolist()], "probes_world": world.tolist(),
               "probes_density": values.tolist()}, open(os.path.join(out_dir, "grid.json"), "w"))


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--render", type=int, default=0, metavar="SPP")
    ap.add_argument("--out", default=None, help="the reference's path without extension (default refs/cornell_smoke)")
    ap.add_argument("--seed", type=int, default=1000)
    ap.add_argument("--constant-check", type=int, default=0, metavar="SPP",
                    help="also compare a constant grid with the homogeneous medium (render_smoke_ref.py)")
    a = ap.parse_args()
    grid = write_vdb(os.path.join(HERE, "smoke.vdb"))
    gltf = os.path.join(HERE, "cornell_smoke.gltf")
    make_gltf(gltf)
    if a.render:
        with tempfile.TemporaryDirectory() as tmp:
            export_for_mitsuba(grid, tmp)
            subprocess.run([MITSUBA_PYTHON, os.path.join(HERE, "render_smoke_ref.py"), "--scene", gltf,
                            "--grid-dir", tmp, "--spp", str(a.render), "--medium", json.dumps(MEDIUM), "--seed", str(a.seed),
                            "--constant-check", str(a.constant_check)]
                           + (["--out", a.out] if a.out else []), check=True)
