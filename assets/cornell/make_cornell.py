#!/usr/bin/env python3
"""Generate assets/cornell/cornell.gltf, ashlight's default scene (the Cornell box).

The numbers below are literal copies of the Mitsuba 3 scene mi.cornell_box()
(mitsuba/python/util.py, pip mitsuba 3.9.1), as published in the shared reference's
cornell_scene.json: every world-space vertex, per-vertex normal, triangle and material
of each shape, the emitter's radiance and the camera.

Output: glTF 2.0, one .gltf file with a single embedded base64 buffer, one mesh
(one indexed TRIANGLES primitive with POSITION + NORMAL) and one node per shape.
Vertices are already world-space, so shape nodes carry no transform.

Usage (from the repository root):
    python3 assets/cornell/make_cornell.py [OUTPUT.gltf]

Standard library only.
"""

import base64
import json
import math
import os
import struct
import sys

# ---------------------------------------------------------------------------
# Scene numbers (from cornell_scene.json)
# ---------------------------------------------------------------------------

# Lambertian reflectances, linear RGB (Rec.709 primaries).
MATERIALS = {
    "white": (0.885809, 0.698859, 0.666422),
    "green": (0.105421, 0.37798, 0.076425),
    "red": (0.570068, 0.0430135, 0.0443706),
}
MATERIAL_ORDER = ["white", "green", "red", "light"]

# The light quad: area emitter, uniform radiance, front side only (along its normal,
# -y); it also reflects with the "white" BSDF.
LIGHT_SHAPE = "light"
LIGHT_REFLECTANCE = "white"
LIGHT_RADIANCE = (18.387, 13.9873, 6.75357)

# Pinhole camera. fov 39.3077 deg is the full angle across the smaller image side;
# the film is square, so it is also the vertical fov (yfov = 0.686049 rad).
CAMERA_ORIGIN = (0.0, 0.0, 3.9)
CAMERA_TARGET = (0.0, 0.0, 0.0)
CAMERA_UP = (0.0, 1.0, 0.0)
CAMERA_FOV_DEG = 39.3077
CAMERA_ASPECT = 1.0
CAMERA_ZNEAR = 0.001
CAMERA_ZFAR = 100.0

# Shapes: world-space vertices, per-vertex normals, triangles (indices into vertices).
SHAPES = [
    {
        "name": "floor",
        "material": "white",
        "vertices": [
            (-1.0, -1.0, 1.0),
            (1.0, -1.0, 1.0),
            (1.0, -1.0, -1.0),
            (-1.0, -1.0, -1.0),
        ],
        "normals": [
            (0.0, 1.0, 0.0),
            (0.0, 1.0, 0.0),
            (0.0, 1.0, 0.0),
            (0.0, 1.0, 0.0),
        ],
        "triangles": [
            (0, 1, 2), (0, 2, 3),
        ],
    },
    {
        "name": "ceiling",
        "material": "white",
        "vertices": [
            (-1.0, 1.0, -1.0),
            (1.0, 1.0, -1.0),
            (1.0, 1.0, 1.0),
            (-1.0, 1.0, 1.0),
        ],
        "normals": [
            (0.0, -1.0, 0.0),
            (0.0, -1.0, 0.0),
            (0.0, -1.0, 0.0),
            (0.0, -1.0, 0.0),
        ],
        "triangles": [
            (0, 1, 2), (0, 2, 3),
        ],
    },
    {
        "name": "back",
        "material": "white",
        "vertices": [
            (-1.0, -1.0, -1.0),
            (1.0, -1.0, -1.0),
            (1.0, 1.0, -1.0),
            (-1.0, 1.0, -1.0),
        ],
        "normals": [
            (0.0, 0.0, 1.0),
            (0.0, 0.0, 1.0),
            (0.0, 0.0, 1.0),
            (0.0, 0.0, 1.0),
        ],
        "triangles": [
            (0, 1, 2), (0, 2, 3),
        ],
    },
    {
        "name": "green-wall",
        "material": "green",
        "vertices": [
            (1.0, -1.0, -1.0),
            (1.0, -1.0, 1.0),
            (1.0, 1.0, 1.0),
            (1.0, 1.0, -1.0),
        ],
        "normals": [
            (-1.0, 0.0, 0.0),
            (-1.0, 0.0, 0.0),
            (-1.0, 0.0, 0.0),
            (-1.0, 0.0, 0.0),
        ],
        "triangles": [
            (0, 1, 2), (0, 2, 3),
        ],
    },
    {
        "name": "red-wall",
        "material": "red",
        "vertices": [
            (-1.0, -1.0, 1.0),
            (-1.0, -1.0, -1.0),
            (-1.0, 1.0, -1.0),
            (-1.0, 1.0, 1.0),
        ],
        "normals": [
            (1.0, 0.0, 0.0),
            (1.0, 0.0, 0.0),
            (1.0, 0.0, 0.0),
            (1.0, 0.0, 0.0),
        ],
        "triangles": [
            (0, 1, 2), (0, 2, 3),
        ],
    },
    {
        "name": "small-box",
        "material": "white",
        "vertices": [
            (0.709602938, -1.0, 0.180820085),
            (0.534179915, -1.0, 0.754602938),
            (-0.039602938, -1.0, 0.579179915),
            (0.135820085, -1.0, 0.005397062),
            (0.709602938, -0.4, 0.180820085),
            (0.135820085, -0.4, 0.005397062),
            (-0.039602938, -0.4, 0.579179915),
            (0.534179915, -0.4, 0.754602938),
            (0.709602938, -1.0, 0.180820085),
            (0.709602938, -0.4, 0.180820085),
            (0.534179915, -0.4, 0.754602938),
            (0.534179915, -1.0, 0.754602938),
            (0.534179915, -1.0, 0.754602938),
            (0.534179915, -0.4, 0.754602938),
            (-0.039602938, -0.4, 0.579179915),
            (-0.039602938, -1.0, 0.579179915),
            (-0.039602938, -1.0, 0.579179915),
            (-0.039602938, -0.4, 0.579179915),
            (0.135820085, -0.4, 0.005397062),
            (0.135820085, -1.0, 0.005397062),
            (0.709602938, -0.4, 0.180820085),
            (0.709602938, -1.0, 0.180820085),
            (0.135820085, -1.0, 0.005397062),
            (0.135820085, -0.4, 0.005397062),
        ],
        "normals": [
            (0.0, -1.0, 0.0),
            (0.0, -1.0, 0.0),
            (0.0, -1.0, 0.0),
            (0.0, -1.0, 0.0),
            (0.0, 1.0, 0.0),
            (0.0, 1.0, 0.0),
            (0.0, 1.0, 0.0),
            (0.0, 1.0, 0.0),
            (0.956304756, 0.0, 0.292371705),
            (0.956304756, 0.0, 0.292371705),
            (0.956304756, 0.0, 0.292371705),
            (0.956304756, 0.0, 0.292371705),
            (-0.292371705, 0.0, 0.956304756),
            (-0.292371705, 0.0, 0.956304756),
            (-0.292371705, 0.0, 0.956304756),
            (-0.292371705, 0.0, 0.956304756),
            (-0.956304756, 0.0, -0.292371705),
            (-0.956304756, 0.0, -0.292371705),
            (-0.956304756, 0.0, -0.292371705),
            (-0.956304756, 0.0, -0.292371705),
            (0.292371705, 0.0, -0.956304756),
            (0.292371705, 0.0, -0.956304756),
            (0.292371705, 0.0, -0.956304756),
            (0.292371705, 0.0, -0.956304756),
        ],
        "triangles": [
            (0, 1, 2), (3, 0, 2), (4, 5, 6), (7, 4, 6), (8, 9, 10), (11, 8, 10),
            (12, 13, 14), (15, 12, 14), (16, 17, 18), (19, 16, 18), (20, 21, 22), (23, 20, 22),
        ],
    },
    {
        "name": "large-box",
        "material": "white",
        "vertices": [
            (-0.139039404, -1.01, -0.65885888),
            (0.04885888, -1.01, -0.089039404),
            (-0.520960596, -1.01, 0.09885888),
            (-0.70885888, -1.01, -0.470960596),
            (-0.139039404, 0.21, -0.65885888),
            (-0.70885888, 0.21, -0.470960596),
            (-0.520960596, 0.21, 0.09885888),
            (0.04885888, 0.21, -0.089039404),
            (-0.139039404, -1.01, -0.65885888),
            (-0.139039404, 0.21, -0.65885888),
            (0.04885888, 0.21, -0.089039404),
            (0.04885888, -1.01, -0.089039404),
            (0.04885888, -1.01, -0.089039404),
            (0.04885888, 0.21, -0.089039404),
            (-0.520960596, 0.21, 0.09885888),
            (-0.520960596, -1.01, 0.09885888),
            (-0.520960596, -1.01, 0.09885888),
            (-0.520960596, 0.21, 0.09885888),
            (-0.70885888, 0.21, -0.470960596),
            (-0.70885888, -1.01, -0.470960596),
            (-0.139039404, 0.21, -0.65885888),
            (-0.139039404, -1.01, -0.65885888),
            (-0.70885888, -1.01, -0.470960596),
            (-0.70885888, 0.21, -0.470960596),
        ],
        "normals": [
            (0.0, -1.0, 0.0),
            (0.0, -1.0, 0.0),
            (0.0, -1.0, 0.0),
            (0.0, -1.0, 0.0),
            (0.0, 1.0, 0.0),
            (0.0, 1.0, 0.0),
            (0.0, 1.0, 0.0),
            (0.0, 1.0, 0.0),
            (0.949699126, 0.0, -0.313163806),
            (0.949699126, 0.0, -0.313163806),
            (0.949699126, 0.0, -0.313163806),
            (0.949699126, 0.0, -0.313163806),
            (0.313163806, 0.0, 0.949699126),
            (0.313163806, 0.0, 0.949699126),
            (0.313163806, 0.0, 0.949699126),
            (0.313163806, 0.0, 0.949699126),
            (-0.949699126, 0.0, 0.313163806),
            (-0.949699126, 0.0, 0.313163806),
            (-0.949699126, 0.0, 0.313163806),
            (-0.949699126, 0.0, 0.313163806),
            (-0.313163806, 0.0, -0.949699126),
            (-0.313163806, 0.0, -0.949699126),
            (-0.313163806, 0.0, -0.949699126),
            (-0.313163806, 0.0, -0.949699126),
        ],
        "triangles": [
            (0, 1, 2), (3, 0, 2), (4, 5, 6), (7, 4, 6), (8, 9, 10), (11, 8, 10),
            (12, 13, 14), (15, 12, 14), (16, 17, 18), (19, 16, 18), (20, 21, 22), (23, 20, 22),
        ],
    },
    {
        "name": "light",
        "material": "white",
        "vertices": [
            (-0.23, 0.99, -0.18),
            (0.23, 0.99, -0.18),
            (0.23, 0.99, 0.2),
            (-0.23, 0.99, 0.2),
        ],
        "normals": [
            (0.0, -1.0, 0.0),
            (0.0, -1.0, 0.0),
            (0.0, -1.0, 0.0),
            (0.0, -1.0, 0.0),
        ],
        "triangles": [
            (0, 1, 2), (0, 2, 3),
        ],
    },
]

# ---------------------------------------------------------------------------
# Small vector helpers
# ---------------------------------------------------------------------------


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def length(a):
    return math.sqrt(dot(a, a))


def normalize(a):
    n = length(a)
    return (a[0] / n, a[1] / n, a[2] / n)


def f32(x):
    """Round a Python float to float32 (what ends up in the buffer)."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def mul(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def f32v(v):
    return tuple(f32(c) for c in v)


def centroid(pts):
    n = float(len(pts))
    return (sum(p[0] for p in pts) / n, sum(p[1] for p in pts) / n, sum(p[2] for p in pts) / n)


# ---------------------------------------------------------------------------
# Geometry checks: winding vs. the given normals
# ---------------------------------------------------------------------------


def oriented_triangles(shape):
    """Return the shape's triangles wound so that (v1-v0)x(v2-v0) points along the
    given vertex normals, and the number of triangles that had to be flipped."""
    verts, norms = shape["vertices"], shape["normals"]
    assert len(verts) == len(norms), shape["name"]
    for n in norms:
        assert abs(length(n) - 1.0) < 1e-6, (shape["name"], n)
    out, flipped = [], 0
    for tri in shape["triangles"]:
        i0, i1, i2 = tri
        assert max(tri) < len(verts) and min(tri) >= 0, (shape["name"], tri)
        fn = cross(sub(verts[i1], verts[i0]), sub(verts[i2], verts[i0]))
        assert length(fn) > 1e-9, ("degenerate triangle", shape["name"], tri)
        vn = normalize(tuple(sum(norms[i][k] for i in tri) for k in range(3)))
        if dot(fn, vn) < 0.0:
            i1, i2 = i2, i1
            flipped += 1
            fn = cross(sub(verts[i1], verts[i0]), sub(verts[i2], verts[i0]))
        fn = normalize(fn)
        # Flat faces: the face normal must agree with every vertex normal.
        for i in (i0, i1, i2):
            assert dot(fn, norms[i]) > 0.9999, ("winding/normal mismatch", shape["name"], tri)
        out.append((i0, i1, i2))
    return out, flipped


# ---------------------------------------------------------------------------
# Camera: look-at -> node rotation (glTF cameras look down their local -Z, +Y up)
# ---------------------------------------------------------------------------


def look_at_quaternion(origin, target, up):
    f = normalize(sub(target, origin))
    z = (-f[0], -f[1], -f[2])
    x = normalize(cross(up, z))
    y = cross(z, x)
    # Rotation matrix with columns x, y, z -> quaternion (x, y, z, w).
    m00, m01, m02 = x[0], y[0], z[0]
    m10, m11, m12 = x[1], y[1], z[1]
    m20, m21, m22 = x[2], y[2], z[2]
    tr = m00 + m11 + m22
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        q = ((m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, 0.25 * s)
    elif m00 > m11 and m00 > m22:
        s = math.sqrt(1.0 + m00 - m11 - m22) * 2.0
        q = (0.25 * s, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s)
    elif m11 > m22:
        s = math.sqrt(1.0 + m11 - m00 - m22) * 2.0
        q = ((m01 + m10) / s, 0.25 * s, (m12 + m21) / s, (m02 - m20) / s)
    else:
        s = math.sqrt(1.0 + m22 - m00 - m11) * 2.0
        q = ((m02 + m20) / s, (m12 + m21) / s, 0.25 * s, (m10 - m01) / s)
    q = normalize4(q)
    # Clean up float noise so that an axis-aligned camera gets exact numbers.
    return [0.0 if abs(c) < 1e-12 else c for c in q]


def normalize4(q):
    n = math.sqrt(sum(c * c for c in q))
    return tuple(c / n for c in q)


# ---------------------------------------------------------------------------
# glTF writer
# ---------------------------------------------------------------------------

FLOAT = 5126
UNSIGNED_SHORT = 5123
ARRAY_BUFFER = 34962
ELEMENT_ARRAY_BUFFER = 34963
TRIANGLES = 4
DATA_PREFIX = "data:application/octet-stream;base64,"


def build_gltf():
    buf = bytearray()
    buffer_views, accessors, meshes, nodes = [], [], [], []
    report = []

    def add_view(data, target):
        while len(buf) % 4:  # keep every view 4-byte aligned
            buf.append(0)
        buffer_views.append(
            {"buffer": 0, "byteOffset": len(buf), "byteLength": len(data), "target": target}
        )
        buf.extend(data)
        return len(buffer_views) - 1

    def add_accessor(view, ctype, count, atype, vmin=None, vmax=None):
        acc = {"bufferView": view, "componentType": ctype, "count": count, "type": atype}
        if vmin is not None:
            acc["min"], acc["max"] = vmin, vmax
        accessors.append(acc)
        return len(accessors) - 1

    for shape in SHAPES:
        name = shape["name"]
        mat = LIGHT_SHAPE if name == LIGHT_SHAPE else shape["material"]
        assert mat in MATERIAL_ORDER, (name, mat)
        tris, flipped = oriented_triangles(shape)
        verts, norms = shape["vertices"], shape["normals"]
        assert len(verts) < 65536

        pos_bytes = b"".join(struct.pack("<3f", *v) for v in verts)
        nrm_bytes = b"".join(struct.pack("<3f", *n) for n in norms)
        idx_bytes = b"".join(struct.pack("<3H", *t) for t in tris)
        v32 = [tuple(f32(c) for c in v) for v in verts]
        pmin = [min(v[k] for v in v32) for k in range(3)]
        pmax = [max(v[k] for v in v32) for k in range(3)]

        a_pos = add_accessor(add_view(pos_bytes, ARRAY_BUFFER), FLOAT, len(verts), "VEC3", pmin, pmax)
        a_nrm = add_accessor(add_view(nrm_bytes, ARRAY_BUFFER), FLOAT, len(norms), "VEC3")
        a_idx = add_accessor(
            add_view(idx_bytes, ELEMENT_ARRAY_BUFFER), UNSIGNED_SHORT, 3 * len(tris), "SCALAR"
        )
        meshes.append(
            {
                "name": name,
                "primitives": [
                    {
                        "attributes": {"POSITION": a_pos, "NORMAL": a_nrm},
                        "indices": a_idx,
                        "material": MATERIAL_ORDER.index(mat),
                        "mode": TRIANGLES,
                    }
                ],
            }
        )
        nodes.append({"name": name, "mesh": len(meshes) - 1})
        report.append((name, mat, len(verts), len(tris), flipped))

    while len(buf) % 4:
        buf.append(0)

    # Materials: Lambertian -> pbrMetallicRoughness with metallic 0, roughness 1, no specular layer.
    def pbr(rgb):
        return {
            "baseColorFactor": [rgb[0], rgb[1], rgb[2], 1.0],
            "metallicFactor": 0.0,
            "roughnessFactor": 1.0,
        }

    # KHR_materials_specular with specularFactor 0 removes glTF's dielectric specular layer (F0 0.04
    # GGX over the diffuse), leaving exactly the Lambertian the reference is defined with.
    lambertian = {"KHR_materials_specular": {"specularFactor": 0.0}}
    materials = [{"name": m, "pbrMetallicRoughness": pbr(MATERIALS[m]), "extensions": dict(lambertian),
                  "doubleSided": False}
                 for m in ("white", "green", "red")]
    strength = max(LIGHT_RADIANCE)
    materials.append(
        {
            "name": "light",
            "pbrMetallicRoughness": pbr(MATERIALS[LIGHT_REFLECTANCE]),
            "emissiveFactor": [c / strength for c in LIGHT_RADIANCE],
            "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": strength}, **lambertian},
            "doubleSided": False,
            "extras": {
                "radiance_rgb": list(LIGHT_RADIANCE),
                "note": "emissiveFactor * emissiveStrength = radiance (linear RGB); front side only",
            },
        }
    )
    assert [m["name"] for m in materials] == MATERIAL_ORDER

    # Camera node.
    yfov = math.radians(CAMERA_FOV_DEG)
    assert abs(yfov - 0.686049) < 1e-6, yfov
    rotation = look_at_quaternion(CAMERA_ORIGIN, CAMERA_TARGET, CAMERA_UP)
    cameras = [
        {
            "name": "camera",
            "type": "perspective",
            "perspective": {
                "yfov": yfov,
                "aspectRatio": CAMERA_ASPECT,
                "znear": CAMERA_ZNEAR,
                "zfar": CAMERA_ZFAR,
            },
        }
    ]
    nodes.append(
        {"name": "camera", "camera": 0, "translation": list(CAMERA_ORIGIN), "rotation": rotation}
    )

    gltf = {
        "asset": {
            "version": "2.0",
            "generator": "ashlight assets/cornell/make_cornell.py (Mitsuba 3 mi.cornell_box() numbers)",
        },
        "extensionsUsed": ["KHR_materials_emissive_strength", "KHR_materials_specular"],
        "scene": 0,
        "scenes": [{"name": "cornell_box", "nodes": list(range(len(nodes)))}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
        "cameras": cameras,
        "accessors": accessors,
        "bufferViews": buffer_views,
        "buffers": [
            {
                "byteLength": len(buf),
                "uri": DATA_PREFIX + base64.b64encode(bytes(buf)).decode("ascii"),
            }
        ],
    }
    return gltf, report, rotation


# ---------------------------------------------------------------------------
# Reading back and checking scenes of ours (also used by ../stability and ../specular)
# ---------------------------------------------------------------------------


def read_meshes(path):
    """{mesh name: (positions, normals, triangles, material dict)} from a file of ours."""
    with open(path) as fh:
        g = json.load(fh)
    uri = g["buffers"][0]["uri"]
    assert uri.startswith(DATA_PREFIX)
    data = base64.b64decode(uri[len(DATA_PREFIX):])
    assert len(data) == g["buffers"][0]["byteLength"]
    ncomp, csize, fmt = {"SCALAR": 1, "VEC3": 3}, {FLOAT: 4, UNSIGNED_SHORT: 2}, {FLOAT: "f", UNSIGNED_SHORT: "H"}

    def acc(i):
        a = g["accessors"][i]
        v = g["bufferViews"][a["bufferView"]]
        off = v.get("byteOffset", 0) + a.get("byteOffset", 0)
        n = a["count"] * ncomp[a["type"]]
        assert off % csize[a["componentType"]] == 0
        assert off + n * csize[a["componentType"]] <= v.get("byteOffset", 0) + v["byteLength"] <= len(data)
        vals = struct.unpack_from("<%d%s" % (n, fmt[a["componentType"]]), data, off)
        k = ncomp[a["type"]]
        return [tuple(vals[j:j + k]) for j in range(0, n, k)] if k > 1 else list(vals)

    out = {}
    for mesh in g["meshes"]:
        (prim,) = mesh["primitives"]
        assert prim.get("mode", TRIANGLES) == TRIANGLES
        P, Nn = acc(prim["attributes"]["POSITION"]), acc(prim["attributes"]["NORMAL"])
        idx = acc(prim["indices"])
        assert len(idx) % 3 == 0 and max(idx) < len(P)
        T = [tuple(idx[j:j + 3]) for j in range(0, len(idx), 3)]
        out[mesh["name"]] = (P, Nn, T, g["materials"][prim["material"]])
    return g, out


def check_facing(rule, fn, tri_pts, where):
    """Face normal fn of the triangle tri_pts against a rule: ("dir", d) along d, ("toward", p) or
    ("away", p) from the point p."""
    kind, x = rule
    if kind == "dir":
        assert dot(fn, normalize(x)) > 0.9999, ("faces the wrong way", where, fn, x)
    elif kind == "toward":
        assert dot(fn, sub(x, centroid(tri_pts))) > 0.0, ("does not face towards", where, fn, x)
    elif kind == "away":
        assert dot(fn, sub(centroid(tri_pts), x)) > 0.0, ("does not face away from", where, fn, x)
    else:
        raise AssertionError(kind)


def self_check(path):
    """Read the file back and check the buffer and accessors."""
    with open(path) as fh:
        g = json.load(fh)
    uri = g["buffers"][0]["uri"]
    assert uri.startswith(DATA_PREFIX)
    data = base64.b64decode(uri[len(DATA_PREFIX):])
    assert len(data) == g["buffers"][0]["byteLength"]
    sizes = {"SCALAR": 1, "VEC3": 3}
    csize = {FLOAT: 4, UNSIGNED_SHORT: 2}
    for acc in g["accessors"]:
        view = g["bufferViews"][acc["bufferView"]]
        assert view["byteOffset"] % csize[acc["componentType"]] == 0
        assert view["byteOffset"] + view["byteLength"] <= len(data)
        assert acc["count"] * sizes[acc["type"]] * csize[acc["componentType"]] == view["byteLength"]
    for mesh, shape in zip(g["meshes"], SHAPES):
        prim = mesh["primitives"][0]
        pos = g["accessors"][prim["attributes"]["POSITION"]]
        idx = g["accessors"][prim["indices"]]
        assert pos["count"] == len(shape["vertices"])
        assert idx["count"] == 3 * len(shape["triangles"])
        view = g["bufferViews"][idx["bufferView"]]
        raw = data[view["byteOffset"]:view["byteOffset"] + view["byteLength"]]
        assert max(struct.unpack("<%dH" % idx["count"], raw)) < pos["count"]


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(here, "cornell.gltf")
    gltf, report, rotation = build_gltf()
    with open(out, "w") as fh:
        json.dump(gltf, fh, indent=1)
        fh.write("\n")
    self_check(out)

    nv = sum(r[2] for r in report)
    nt = sum(r[3] for r in report)
    nf = sum(r[4] for r in report)
    print("wrote %s" % out)
    print("%-11s %-6s %5s %5s %8s" % ("shape", "mat", "verts", "tris", "flipped"))
    for name, mat, v, t, f in report:
        print("%-11s %-6s %5d %5d %8d" % (name, mat, v, t, f))
    print("total: %d shapes, %d triangles, %d vertices; %d triangles needed their winding flipped"
          % (len(report), nt, nv, nf))
    print("camera: translation %s, rotation (xyzw) %s, yfov %.6f rad"
          % (list(CAMERA_ORIGIN), rotation, math.radians(CAMERA_FOV_DEG)))
    print("buffer: %d bytes" % gltf["buffers"][0]["byteLength"])


if __name__ == "__main__":
    main()
