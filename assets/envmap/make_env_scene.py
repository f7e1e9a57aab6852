#!/usr/bin/env python3
"""Generate the environment-map orientation test of tests/env_map.rs and the env-lit glossy scene of the
README's `converge` chart (assets/envmap/; env_glossy.gltf is described at GLOSSY below):

  env_asym_64x32.exr  a 64 x 32 lat-long map of linear RGB radiance (float32, ZIP), asymmetric on
                      purpose: a smooth colour gradient (red grows with u, blue with v) plus three
                      Gaussian blobs: red at u = 0.5 (+X in the glTF convention), green at u = 0.75
                      (+Z), blue at u = 0.25 (-Z), all on the horizon, and a white one high in the sky
                      at u = 0.6. A map read mirrored, turned or upside down gives a different image.
  env_spheres.gltf    two UV spheres of radius 0.5 (32 x 16 segments, smooth normals): a Lambertian grey
                      (baseColor 0.8, metallic 0, roughness 1, KHR_materials_specular specularFactor 0:
                      no glTF specular layer, exactly Mitsuba's `diffuse`) at x = -0.6, a perfect mirror
                      (baseColor 1, metallic 1, roughness 0: Schlick with F0 = 1 is exactly 1, Mitsuba's
                      `conductor`) at x = +0.6; a perspective camera at (0.4, 0.35, 3) looking at the
                      origin, yfov 0.75, so the map is seen directly around and in the mirror.

Usage (Mitsuba peer venv: numpy, OpenEXR):  python assets/envmap/make_env_scene.py
Then make_reference.sh renders the Mitsuba reference of the scene lit by the map.
"""
import base64
import json
import math
import os
import struct

import numpy as np
import OpenEXR

HERE = os.path.dirname(os.path.abspath(__file__))


def env_map(w=64, h=32):
    u = (np.arange(w) + 0.5) / w
    v = (np.arange(h) + 0.5) / h
    U, V = np.meshgrid(u, v)
    img = np.zeros((h, w, 3))
    img[..., 0] = 0.15 + 0.5 * U
    img[..., 1] = 0.2
    img[..., 2] = 0.1 + 0.6 * V

    def blob(cu, cv, s, rgb):
        du = np.minimum(np.abs(U - cu), 1 - np.abs(U - cu))
        g = np.exp(-(du ** 2 + (V - cv) ** 2) / (2 * s * s))
        img[...] += g[..., None] * np.array(rgb)

    blob(0.5, 0.5, 0.04, (6.0, 0.3, 0.2))   # +X
    blob(0.75, 0.5, 0.04, (0.2, 5.0, 0.3))  # +Z
    blob(0.25, 0.5, 0.04, (0.3, 0.4, 6.0))  # -Z
    blob(0.6, 0.15, 0.05, (4.0, 4.0, 4.0))  # high, towards +X+Z
    return img.astype(np.float32)


def uv_sphere(centre, r, nu=32, nv=16):
    pos, nrm, idx = [], [], []
    for j in range(nv + 1):
        th = math.pi * j / nv
        for i in range(nu + 1):
            ph = 2 * math.pi * i / nu
            n = (math.sin(th) * math.cos(ph), math.cos(th), -math.sin(th) * math.sin(ph))
            nrm.append(n)
            pos.append(tuple(c + r * x for c, x in zip(centre, n)))
    for j in range(nv):
        for i in range(nu):
            a, b = j * (nu + 1) + i, j * (nu + 1) + i + 1
            c, d = a + nu + 1, b + nu + 1
            if j != 0:
                idx.append((a, c, b))
            if j != nv - 1:
                idx.append((b, c, d))
    return pos, nrm, idx


def ground(y=-0.5, s=4.0):
    pos = [(-s, y, -s), (-s, y, s), (s, y, s), (s, y, -s)]
    return pos, [(0.0, 1.0, 0.0)] * 4, [(0, 1, 2), (0, 2, 3)]


def gltf(materials=None, with_ground=False):
    meshes, accessors, views, blob = [], [], [], b""
    shapes = [(uv_sphere((-0.6, 0.0, 0.0), 0.5), 0), (uv_sphere((0.6, 0.0, 0.0), 0.5), 1)]
    if with_ground:
        shapes.append((ground(), 2))
    for k, ((pos, nrm, idx), mat) in enumerate(shapes):
        for data, fmt, kind, comps, target in ((pos, "3f", "VEC3", 3, 34962), (nrm, "3f", "VEC3", 3, 34962),
                                               (idx, "3I", "SCALAR", 1, 34963)):
            raw = b"".join(struct.pack("<" + fmt, *t) for t in data)
            views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(raw), "target": target})
            blob += raw
            acc = {"bufferView": len(views) - 1, "componentType": 5126 if fmt == "3f" else 5125,
                   "count": len(data) * (1 if comps == 3 else 3), "type": kind}
            if data is pos:
                acc["min"] = [min(p[a] for p in pos) for a in range(3)]
                acc["max"] = [max(p[a] for p in pos) for a in range(3)]
            accessors.append(acc)
        base = 3 * k
        meshes.append({"primitives": [{"attributes": {"POSITION": base, "NORMAL": base + 1}, "indices": base + 2,
                                       "material": mat}]})
    eye, target = np.array([0.4, 0.35, 3.0]), np.zeros(3)
    f = (target - eye) / np.linalg.norm(target - eye)  # camera -Z
    z = -f
    x = np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    m = np.array([x, y, z]).T  # columns
    # rotation matrix -> quaternion (x, y, z, w)
    w = math.sqrt(max(0.0, 1 + m[0, 0] + m[1, 1] + m[2, 2])) / 2
    q = [(m[2, 1] - m[1, 2]) / (4 * w), (m[0, 2] - m[2, 0]) / (4 * w), (m[1, 0] - m[0, 1]) / (4 * w), w]
    return {
        "asset": {"version": "2.0", "generator": "assets/envmap/make_env_scene.py"},
        "extensionsUsed": ["KHR_materials_specular"],
        "scene": 0,
        "scenes": [{"nodes": list(range(len(shapes) + 1))}],
        "nodes": [{"mesh": k} for k in range(len(shapes))]
        + [{"camera": 0, "translation": eye.tolist(), "rotation": q}],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.75, "znear": 0.01, "aspectRatio": 1.0}}],
        "meshes": meshes,
        "materials": materials or [
            {"name": "grey", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1], "metallicFactor": 0,
                                                      "roughnessFactor": 1},
             "extensions": {"KHR_materials_specular": {"specularFactor": 0.0}}},
            {"name": "mirror", "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 1,
                                                        "roughnessFactor": 0}},
        ],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(blob),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}],
    }


def main():
    img = env_map()
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"RGB": img}) as f:
        f.write(os.path.join(HERE, "env_asym_64x32.exr"))
    with open(os.path.join(HERE, "env_spheres.gltf"), "w") as fh:
        json.dump(gltf(), fh, indent=1)
    with open(os.path.join(HERE, "env_glossy.gltf"), "w") as fh:
        json.dump(gltf(GLOSSY, with_ground=True), fh, indent=1)
    print("wrote env_asym_64x32.exr, env_spheres.gltf and env_glossy.gltf")


# env_glossy.gltf (the `converge` chart of env sampling, README): the same spheres as a rough gold
# metal (roughness 0.3) and a glossy red plastic (roughness 0.2, glTF's default specular layer), on a
# grey Lambertian ground plane at y = -0.5.
GLOSSY = [
    {"name": "gold", "pbrMetallicRoughness": {"baseColorFactor": [1.0, 0.78, 0.34, 1], "metallicFactor": 1,
                                              "roughnessFactor": 0.3}},
    {"name": "red plastic", "pbrMetallicRoughness": {"baseColorFactor": [0.7, 0.08, 0.05, 1], "metallicFactor": 0,
                                                     "roughnessFactor": 0.2}},
    {"name": "ground", "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1], "metallicFactor": 0,
                                                "roughnessFactor": 1},
     "extensions": {"KHR_materials_specular": {"specularFactor": 0.0}}},
]


if __name__ == "__main__":
    main()
