#!/usr/bin/env python3
"""A scene of more triangles with the same look: a glTF scene (the default Cornell box) with N small
white cubes (12 triangles each) added at random, fixed seed, floating in the box. Used to find where
the inline traversal stops paying (README "Speed: Tiny scenes"):

    python3 assets/bench/add_cubes.py assets/cornell/cornell.gltf /tmp/c5.gltf 5   # 36 + 60 triangles

Standard library only. The input must keep its buffer embedded (a data: URI), as cornell.gltf does.
"""
import base64
import json
import random
import struct
import sys


def main():
    if len(sys.argv) != 4:
        sys.exit("usage: add_cubes.py IN.gltf OUT.gltf N")
    g = json.load(open(sys.argv[1]))
    n = int(sys.argv[3])
    random.seed(7)
    buf = bytearray(base64.b64decode(g["buffers"][0]["uri"].split(",")[1]))
    pos, idx = [], []
    for _ in range(n):
        s = random.uniform(0.04, 0.1)
        cx, cy, cz = random.uniform(-0.8, 0.8), random.uniform(-0.2, 0.8), random.uniform(-0.8, 0.5)
        b = len(pos)
        for k in range(8):
            pos.append((cx + (s if k & 1 else -s), cy + (s if k & 2 else -s), cz + (s if k & 4 else -s)))
        # The six faces, counter-clockwise seen from outside.
        for q in [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]:
            a, bb, cc, d = [b + x for x in q]
            idx += [a, bb, cc, a, cc, d]
    while len(buf) % 4:
        buf.append(0)
    off_p = len(buf)
    buf += b"".join(struct.pack("<3f", *p) for p in pos)
    off_i = len(buf)
    buf += b"".join(struct.pack("<I", i) for i in idx)
    g["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(bytes(buf)).decode()
    g["buffers"][0]["byteLength"] = len(buf)
    nv, na = len(g["bufferViews"]), len(g["accessors"])
    g["bufferViews"] += [
        {"buffer": 0, "byteOffset": off_p, "byteLength": 12 * len(pos)},
        {"buffer": 0, "byteOffset": off_i, "byteLength": 4 * len(idx)},
    ]
    lo = [min(p[k] for p in pos) for k in range(3)]
    hi = [max(p[k] for p in pos) for k in range(3)]
    g["accessors"] += [
        {"bufferView": nv, "componentType": 5126, "count": len(pos), "type": "VEC3", "min": lo, "max": hi},
        {"bufferView": nv + 1, "componentType": 5125, "count": len(idx), "type": "SCALAR"},
    ]
    g["meshes"].append({"name": "cubes", "primitives": [{"attributes": {"POSITION": na}, "indices": na + 1, "material": 0, "mode": 4}]})
    g["nodes"].append({"name": "cubes", "mesh": len(g["meshes"]) - 1})
    g["scenes"][0]["nodes"].append(len(g["nodes"]) - 1)
    json.dump(g, open(sys.argv[2], "w"))


if __name__ == "__main__":
    main()
