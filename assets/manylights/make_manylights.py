#!/usr/bin/env python3
"""Write the many-light test scene: thousands of small emissive triangles of varied power at varied
distances over a diffuse floor, for comparing `--light-sampler power` with `--light-sampler bvh`.

    python3 assets/manylights/make_manylights.py [OUT.glb] [--count 10000] [--seed 1]

Layout (metres, +Y up): a grey Lambertian floor 60 x 60 at y = 0 and a back wall at z = -30; COUNT
emissive triangles (edge 0.04-0.2) scattered uniformly over x, z in [-30, 30] at heights 0.2-4, each
facing down with a random tilt of up to 70 degrees, a tenth of them facing up (they light nothing
directly: a power sampler still picks them, the light BVH's orientation cones skip them). Emitters use
one of 8 materials of emissive strength 1 to 128 (KHR_materials_emissive_strength), so power varies
over about four orders of magnitude. A camera at (0, 5, 14) looks at (0, 0, -4): every visible floor
point is lit mostly by a few nearby emitters among COUNT, the case a power-only sampler handles badly.
Deterministic for a given seed (Python's random). Standard library only.
"""
import argparse
import json
import math
import random
import struct


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out", nargs="?", default="assets/manylights/manylights.glb")
    ap.add_argument("--count", type=int, default=10000)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    rng = random.Random(a.seed)

    strengths = [2.0 ** k for k in range(8)]  # 1 .. 128
    # Geometry: floor and wall (material 0), then emitters grouped by material (one primitive each).
    floor = [(-30, 0, -30), (-30, 0, 30), (30, 0, 30), (30, 0, -30)]  # faces +y (CCW seen from above)
    wall = [(-30, 0, -30), (30, 0, -30), (30, 8, -30), (-30, 8, -30)]  # faces +z
    groups = [[] for _ in strengths]
    for _ in range(a.count):
        c = (rng.uniform(-30, 30), rng.uniform(0.2, 4.0), rng.uniform(-30, 30))
        size = rng.uniform(0.04, 0.2)
        # Normal: down with a tilt up to 70 degrees; a tenth face up.
        tilt = math.radians(rng.uniform(0, 70))
        phi = rng.uniform(0, 2 * math.pi)
        n = (math.sin(tilt) * math.cos(phi), -math.cos(tilt), math.sin(tilt) * math.sin(phi))
        if rng.random() < 0.1:
            n = (n[0], -n[1], n[2])
        # Two tangents perpendicular to n.
        h = (1.0, 0.0, 0.0) if abs(n[0]) < 0.9 else (0.0, 0.0, 1.0)
        t = cross(h, n)
        t = scale(t, 1.0 / norm(t))
        b = cross(n, t)
        verts = []
        for k in range(3):
            ang = 2 * math.pi * k / 3
            verts.append(tuple(c[i] + size * (math.cos(ang) * t[i] + math.sin(ang) * b[i]) for i in range(3)))
        # Winding so the face normal (p1 - p0) x (p2 - p0) is n.
        fn = cross(sub(verts[1], verts[0]), sub(verts[2], verts[0]))
        if dot(fn, n) < 0:
            verts[1], verts[2] = verts[2], verts[1]
        groups[rng.randrange(len(strengths))].append(verts)

    blob = bytearray()
    views, accessors, primitives = [], [], []

    def add_positions(verts):
        off = len(blob)
        for v in verts:
            blob.extend(struct.pack("<3f", *v))
        views.append({"buffer": 0, "byteOffset": off, "byteLength": 12 * len(verts)})
        accessors.append({
            "bufferView": len(views) - 1, "componentType": 5126, "count": len(verts), "type": "VEC3",
            "min": [min(v[i] for v in verts) for i in range(3)],
            "max": [max(v[i] for v in verts) for i in range(3)],
        })
        return len(accessors) - 1

    def add_indices(idx):
        off = len(blob)
        for i in idx:
            blob.extend(struct.pack("<I", i))
        views.append({"buffer": 0, "byteOffset": off, "byteLength": 4 * len(idx)})
        accessors.append({"bufferView": len(views) - 1, "componentType": 5125, "count": len(idx), "type": "SCALAR"})
        return len(accessors) - 1

    quads = floor + wall
    primitives.append({"attributes": {"POSITION": add_positions(quads)},
                       "indices": add_indices([0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7]), "material": 0})
    for m, tris in enumerate(groups):
        if not tris:
            continue
        flat = [v for tri in tris for v in tri]
        primitives.append({"attributes": {"POSITION": add_positions(flat)}, "material": 1 + m})

    materials = [{"name": "floor", "pbrMetallicRoughness": {"baseColorFactor": [0.6, 0.6, 0.6, 1.0],
                                                            "metallicFactor": 0.0, "roughnessFactor": 1.0}}]
    for k, s in enumerate(strengths):
        # Colours vary too (warm to cool), so the channels' power differs.
        col = [1.0, 0.55 + 0.45 * k / 7, 0.3 + 0.7 * (7 - k) / 7]
        materials.append({
            "name": f"emitter_{k}",
            "pbrMetallicRoughness": {"baseColorFactor": [0.0, 0.0, 0.0, 1.0], "metallicFactor": 0.0},
            "emissiveFactor": col,
            "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": s}},
        })

    # Camera at (0, 5, 14) looking at (0, 0, -4): rotation about +X by the pitch angle.
    eye, target = (0.0, 5.0, 14.0), (0.0, 0.0, -4.0)
    d = sub(target, eye)
    pitch = math.atan2(d[1], -d[2])  # negative: looking down
    q = [math.sin(pitch / 2), 0.0, 0.0, math.cos(pitch / 2)]
    doc = {
        "asset": {"version": "2.0", "generator": "assets/manylights/make_manylights.py"},
        "extensionsUsed": ["KHR_materials_emissive_strength"],
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"mesh": 0, "name": "many lights"}, {"camera": 0, "translation": list(eye), "rotation": q}],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.9, "znear": 0.01, "aspectRatio": 1.0}}],
        "meshes": [{"primitives": primitives}],
        "materials": materials,
        "buffers": [{"byteLength": len(blob)}],
        "bufferViews": views,
        "accessors": accessors,
    }
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * ((-len(js)) % 4)
    blob += b"\0" * ((-len(blob)) % 4)
    out = struct.pack("<III", 0x46546C67, 2, 12 + 8 + len(js) + 8 + len(blob))
    out += struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(blob), 0x004E4942) + bytes(blob)
    with open(a.out, "wb") as f:
        f.write(out)
    print(f"{a.out}: {a.count} emitters in {sum(1 for g in groups if g)} materials, {len(out)} bytes")


def sub(a, b):
    return tuple(x - y for x, y in zip(a, b))


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def norm(a):
    return math.sqrt(dot(a, a))


def scale(a, s):
    return tuple(x * s for x in a)


if __name__ == "__main__":
    main()
