#!/usr/bin/env python3
"""Writes veach.gltf: a Veach-style multiple importance sampling scene (Veach 1997, fig. 9.2).

Four glossy metal plates of increasing smoothness (GGX roughness 0.35, 0.2, 0.1, 0.05 from front
to back... see PLATES) reflect four spherical lights of increasing size and equal power toward the
camera. Light sampling wins on the rough plates with small lights, BSDF sampling on the smooth
plates with big lights; MIS should be no worse than the better of the two everywhere.
A dark diffuse floor and back wall catch the rest. Standard library only; run from anywhere:
    python3 assets/veach/make_veach.py
"""
import base64
import json
import math
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))

CAMERA = (0.0, 2.0, 8.0)
TARGET = (0.0, 0.2, 0.0)
YFOV = math.radians(35.0)
LIGHT_CENTRE_Y, LIGHT_Z = 3.0, -2.5
# (x, radius) of the four lights; radiance scales as 1 / r^2 so every light emits the same power.
LIGHTS = [(-2.25, 0.03), (-0.75, 0.1), (0.75, 0.3), (2.25, 0.9)]
LIGHT_POWER_RADIANCE = 0.04  # radiance * r^2
# (y, z, roughness) of the plates' centres, front (lowest) to back.
PLATES = [(-0.9, 1.6, 0.35), (-0.3, 0.8, 0.2), (0.3, 0.0, 0.1), (0.9, -0.8, 0.05)]
PLATE_HALF_WIDTH, PLATE_HALF_DEPTH = 3.2, 0.32


def sub(a, b):
    return tuple(x - y for x, y in zip(a, b))


def add(a, b):
    return tuple(x + y for x, y in zip(a, b))


def mul(a, s):
    return tuple(x * s for x in a)


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def normalize(a):
    n = math.sqrt(dot(a, a))
    return tuple(x / n for x in a)


def icosphere(centre, radius, levels=2):
    t = (1.0 + math.sqrt(5.0)) / 2.0
    v = [normalize(p) for p in [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
                                (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]]
    faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2),
             (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5),
             (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    tris = [tuple(v[i] for i in f) for f in faces]
    for _ in range(levels):
        nxt = []
        for a, b, c in tris:
            ab, bc, ca = normalize(add(a, b)), normalize(add(b, c)), normalize(add(c, a))
            nxt += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        tris = nxt
    out = []
    for tri in tris:
        p = [add(centre, mul(q, radius)) for q in tri]
        assert dot(cross(sub(p[1], p[0]), sub(p[2], p[0])), sub(p[0], centre)) > 0, "light faces outward"
        out.append(p)
    return out


def quad(centre, u, v):
    """Two triangles of the rectangle centre +- u +- v, front face along u x v."""
    c = [add(add(centre, mul(u, su)), mul(v, sv)) for su, sv in [(-1, -1), (1, -1), (1, 1), (-1, 1)]]
    return [(c[0], c[1], c[2]), (c[0], c[2], c[3])]


# Non-metals without glTF's dielectric specular layer (specularFactor 0): the floor, wall and lights
# are purely Lambertian, so only the plates are glossy.
LAMBERTIAN = {"KHR_materials_specular": {"specularFactor": 0.0}}


def build():
    shapes = []  # (name, material index, triangles)
    materials = [
        {"name": "dark-diffuse", "pbrMetallicRoughness": {"baseColorFactor": [0.1, 0.1, 0.1, 1], "metallicFactor": 0.0, "roughnessFactor": 1.0},
         "extensions": dict(LAMBERTIAN)},
    ]
    light_centre = (0.0, LIGHT_CENTRE_Y, LIGHT_Z)
    for i, (y, z, rough) in enumerate(PLATES):
        p = (0.0, y, z)
        n = normalize(add(normalize(sub(CAMERA, p)), normalize(sub(light_centre, p))))
        u = (PLATE_HALF_WIDTH, 0.0, 0.0)
        v = mul(normalize(cross(n, (1.0, 0.0, 0.0))), PLATE_HALF_DEPTH)
        tris = quad(p, u, v)
        for t in tris:
            assert dot(cross(sub(t[1], t[0]), sub(t[2], t[0])), n) > 0, "plate faces the camera and lights"
        materials.append({"name": f"plate-{i}-roughness-{rough}",
                          "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1], "metallicFactor": 1.0, "roughnessFactor": rough}})
        shapes.append((f"plate-{i}", len(materials) - 1, tris))
    for i, (x, r) in enumerate(LIGHTS):
        radiance = LIGHT_POWER_RADIANCE / (r * r)
        materials.append({"name": f"light-{i}-radius-{r}", "emissiveFactor": [1.0, 1.0, 1.0],
                          "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": radiance}, **LAMBERTIAN},
                          "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0.0, "roughnessFactor": 1.0}})
        shapes.append((f"light-{i}", len(materials) - 1, icosphere((x, LIGHT_CENTRE_Y, LIGHT_Z), r)))
    # Floor (y = -1.6, facing up) and back wall (z = -4, facing the camera).
    shapes.append(("floor", 0, quad((0.0, -1.6, -1.0), (0.0, 0.0, 6.0), (6.0, 0.0, 0.0))))
    shapes.append(("back-wall", 0, quad((0.0, 2.0, -4.0), (6.0, 0.0, 0.0), (0.0, 4.0, 0.0))))
    for name, _, tris in shapes[-2:]:
        pass
    return shapes, materials


def write(path):
    shapes, materials = build()
    blob = bytearray()
    accessors, views, meshes, nodes = [], [], [], []
    for name, mat, tris in shapes:
        pos = [c for t in tris for p in t for c in p]
        mn = [min(pos[i::3]) for i in range(3)]
        mx = [max(pos[i::3]) for i in range(3)]
        off = len(blob)
        blob += struct.pack(f"<{len(pos)}f", *pos)
        views.append({"buffer": 0, "byteOffset": off, "byteLength": 4 * len(pos), "target": 34962})
        accessors.append({"bufferView": len(views) - 1, "componentType": 5126, "count": len(pos) // 3,
                          "type": "VEC3", "min": mn, "max": mx})
        meshes.append({"name": name, "primitives": [{"attributes": {"POSITION": len(accessors) - 1}, "material": mat, "mode": 4}]})
        nodes.append({"name": name, "mesh": len(meshes) - 1})
    # Camera node: look-at as a rotation quaternion (columns right, up, back).
    f = normalize(sub(TARGET, CAMERA))
    r = normalize(cross(f, (0.0, 1.0, 0.0)))
    u = cross(r, f)
    b = mul(f, -1.0)
    m = [[r[0], u[0], b[0]], [r[1], u[1], b[1]], [r[2], u[2], b[2]]]
    w = math.sqrt(max(0.0, 1.0 + m[0][0] + m[1][1] + m[2][2])) / 2.0
    q = [(m[2][1] - m[1][2]) / (4 * w), (m[0][2] - m[2][0]) / (4 * w), (m[1][0] - m[0][1]) / (4 * w), w]
    nodes.append({"name": "camera", "camera": 0, "translation": list(CAMERA), "rotation": q})
    gltf = {
        "asset": {"version": "2.0", "generator": "ashlight assets/veach/make_veach.py"},
        "extensionsUsed": ["KHR_materials_emissive_strength", "KHR_materials_specular"],
        "scene": 0,
        "scenes": [{"nodes": list(range(len(nodes)))}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
        "cameras": [{"type": "perspective", "perspective": {"yfov": YFOV, "aspectRatio": 4 / 3, "znear": 0.01, "zfar": 100.0}}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(blob)).decode()}],
    }
    with open(path, "w") as fh:
        json.dump(gltf, fh, indent=1)
        fh.write("\n")
    print(f"{path}: {sum(len(t) for _, _, t in shapes)} triangles, {len(materials)} materials")


if __name__ == "__main__":
    write(os.path.join(HERE, "veach.gltf"))
