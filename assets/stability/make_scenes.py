#!/usr/bin/env python3
"""Generate assets/stability/*.gltf: small scenes built where sampling methods fail.

Each scene is a glTF 2.0 file with one embedded base64 buffer, one mesh per shape (one indexed
TRIANGLES primitive with POSITION + NORMAL), one node per shape (world-space vertices, no
transform) and one perspective camera node. Materials are Lambertian by the project's convention:
pbrMetallicRoughness with metallicFactor 0, roughnessFactor 1, baseColorFactor = albedo,
KHR_materials_specular specularFactor 0 (no dielectric specular layer: exactly Lambertian),
doubleSided false; emission is emissiveFactor (max component 1) x KHR_materials_emissive_strength.

The Cornell-box scenes reuse the numbers of assets/cornell/make_cornell.py (imported, so there is
one copy of them), and cornell_unit.gltf is checked to hold exactly the geometry of
assets/cornell/cornell.gltf.

Every triangle is checked, on the data read back from the written file:
  * non-degenerate triangles: the CCW face normal (v1-v0)x(v2-v0) agrees with all three vertex
    normals (dot > 0.9999) and faces where the shape must face (into the room, out of a box, down
    for a ceiling light, ...);
  * the triangles that are meant to be degenerate (cornell_slivers) have exactly zero area in the
    float32 positions, and no other triangle has.

Scenes (see README.md and manifest.json for what each stresses and what it must equal):
  cornell_unit, tiny_light, huge_dim_light, occluded_light, grazing_plane, cornell_scale_1e-3,
  cornell_scale_1e4, cornell_slivers, cornell_coincident, small_opening

Usage (from the repository root):
    python3 assets/stability/make_scenes.py [OUTPUT_DIR]     (default: this script's folder)

Standard library only.
"""

import base64
import importlib.util
import json
import math
import os
import struct
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
CORNELL_DIR = os.path.join(HERE, "..", "cornell")


def _load_make_cornell():
    sys.dont_write_bytecode = True  # no __pycache__ next to make_cornell.py
    spec = importlib.util.spec_from_file_location("make_cornell", os.path.join(CORNELL_DIR, "make_cornell.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


MC = _load_make_cornell()

# ---------------------------------------------------------------------------
# Helpers shared with make_cornell.py (one copy of them)
# ---------------------------------------------------------------------------

sub, dot, cross, length, normalize, f32 = MC.sub, MC.dot, MC.cross, MC.length, MC.normalize, MC.f32
add, mul, f32v, centroid = MC.add, MC.mul, MC.f32v, MC.centroid
read_meshes, check_facing = MC.read_meshes, MC.check_facing
FLOAT, UNSIGNED_SHORT, ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER, TRIANGLES = (
    MC.FLOAT, MC.UNSIGNED_SHORT, MC.ARRAY_BUFFER, MC.ELEMENT_ARRAY_BUFFER, MC.TRIANGLES)
DATA_PREFIX = MC.DATA_PREFIX




# ---------------------------------------------------------------------------
# Shapes
#
# A shape is a dict: name, material, vertices, normals, triangles, facing, degenerate.
#   facing: ("dir", n)     every face normal equals the unit vector n (dot > 0.9999)
#           ("toward", p)  every face normal points towards the point p (rooms)
#           ("away", p)    every face normal points away from p (closed boxes)
#   degenerate: indices of the triangles that are meant to have zero area
# ---------------------------------------------------------------------------


def quad(name, material, corners, normal):
    """A planar quad from 4 corners in CCW order seen from the front (the side `normal` points
    to): triangles (0,1,2), (0,2,3)."""
    n = normalize(normal)
    return {
        "name": name, "material": material, "vertices": [tuple(c) for c in corners],
        "normals": [n] * 4, "triangles": [(0, 1, 2), (0, 2, 3)],
        "facing": ("dir", n), "degenerate": set(),
    }


def cornell_shapes():
    """The Cornell box of make_cornell.py as shapes with a facing rule each."""
    out = []
    for s in MC.SHAPES:
        tris, flipped = MC.oriented_triangles(s)
        assert flipped == 0, s["name"]
        name = s["name"]
        if name in ("floor", "ceiling", "back", "green-wall", "red-wall"):
            facing = ("toward", (0.0, 0.0, 0.0))
        elif name in ("small-box", "large-box"):
            facing = ("away", centroid(s["vertices"]))
        elif name == MC.LIGHT_SHAPE:
            facing = ("dir", (0.0, -1.0, 0.0))
        else:
            raise AssertionError(name)
        out.append({
            "name": name,
            "material": "light" if name == MC.LIGHT_SHAPE else s["material"],
            "vertices": [tuple(v) for v in s["vertices"]],
            "normals": [tuple(n) for n in s["normals"]],
            "triangles": [tuple(t) for t in tris],
            "facing": facing, "degenerate": set(),
        })
    return out


def cornell_materials(light_radiance=MC.LIGHT_RADIANCE):
    mats = {m: {"albedo": MC.MATERIALS[m], "radiance": None} for m in ("white", "green", "red")}
    mats["light"] = {"albedo": MC.MATERIALS[MC.LIGHT_REFLECTANCE], "radiance": tuple(light_radiance)}
    return mats


def cornell_camera(scale=1.0):
    return {
        "origin": mul(MC.CAMERA_ORIGIN, scale), "target": mul(MC.CAMERA_TARGET, scale), "up": MC.CAMERA_UP,
        "yfov": math.radians(MC.CAMERA_FOV_DEG), "aspect": MC.CAMERA_ASPECT,
        "znear": MC.CAMERA_ZNEAR * scale, "zfar": MC.CAMERA_ZFAR * scale,
    }


def shape_by_name(shapes, name):
    (s,) = [s for s in shapes if s["name"] == name]
    return s


def scaled(shapes, k):
    out = []
    for s in shapes:
        kind, v = s["facing"]
        facing = (kind, v) if kind == "dir" else (kind, mul(v, k))
        out.append({**s, "vertices": [mul(p, k) for p in s["vertices"]], "facing": facing,
                    "degenerate": set(s["degenerate"])})
    return out


def copy_shape(s, name):
    return {**s, "name": name, "vertices": list(s["vertices"]), "normals": list(s["normals"]),
            "triangles": list(s["triangles"]), "degenerate": set(s["degenerate"])}


def add_degenerate(shape, points, normal, tris_local):
    """Append points (with one normal) to shape and the triangles tris_local (indices into
    points) as intentionally degenerate triangles."""
    base = len(shape["vertices"])
    shape["vertices"].extend(tuple(p) for p in points)
    shape["normals"].extend([normalize(normal)] * len(points))
    for t in tris_local:
        shape["degenerate"].add(len(shape["triangles"]))
        shape["triangles"].append(tuple(base + i for i in t))


# ---------------------------------------------------------------------------
# The scenes
# ---------------------------------------------------------------------------

SCENES = []


def scene(fn):
    SCENES.append(fn)
    return fn


@scene
def cornell_unit():
    return {"name": "cornell_unit", "shapes": cornell_shapes(), "materials": cornell_materials(),
            "camera": cornell_camera()}


LIGHT_SHRINK = 1e-3  # each side 1000x smaller


@scene
def tiny_light():
    shapes = cornell_shapes()
    light = shape_by_name(shapes, "light")
    c = centroid(light["vertices"])  # (0, 0.99, 0.01)
    light["vertices"] = [add(c, mul(sub(p, c), LIGHT_SHRINK)) for p in light["vertices"]]
    k = 1.0 / (LIGHT_SHRINK * LIGHT_SHRINK)  # radiance x 1e6: the same power
    return {"name": "tiny_light", "shapes": shapes,
            "materials": cornell_materials(mul(MC.LIGHT_RADIANCE, k)), "camera": cornell_camera()}


@scene
def huge_dim_light():
    grey = "grey"
    shapes = [quad("floor", grey, [(-2, 0, 2), (2, 0, 2), (2, 0, -2), (-2, 0, -2)], (0, 1, 0))]
    # A 0.6 box standing on the floor, turned 30 degrees about +y; faces point outwards. It has
    # no bottom face: that would lie on the floor, back to back with it, and nothing sees it.
    h, a = 0.3, math.radians(30.0)
    ca, sa = math.cos(a), math.sin(a)

    def P(x, y, z):
        return (ca * x + sa * z, y, -sa * x + ca * z)

    def N(x, y, z):
        return P(x, y, z)

    box = {"name": "box", "material": grey, "vertices": [], "normals": [], "triangles": [],
           "facing": ("away", (0.0, h, 0.0)), "degenerate": set()}
    faces = [  # (normal, 4 corners CCW seen from outside)
        ((0, 1, 0), [(-h, 2 * h, h), (h, 2 * h, h), (h, 2 * h, -h), (-h, 2 * h, -h)]),
        ((0, 0, 1), [(-h, 0, h), (h, 0, h), (h, 2 * h, h), (-h, 2 * h, h)]),
        ((0, 0, -1), [(h, 0, -h), (-h, 0, -h), (-h, 2 * h, -h), (h, 2 * h, -h)]),
        ((1, 0, 0), [(h, 0, h), (h, 0, -h), (h, 2 * h, -h), (h, 2 * h, h)]),
        ((-1, 0, 0), [(-h, 0, -h), (-h, 0, h), (-h, 2 * h, h), (-h, 2 * h, -h)]),
    ]
    for n, quad_pts in faces:
        b = len(box["vertices"])
        box["vertices"].extend(P(*p) for p in quad_pts)
        box["normals"].extend([N(*n)] * 4)
        box["triangles"].extend([(b, b + 1, b + 2), (b, b + 2, b + 3)])
    shapes.append(box)
    H, S = 50.0, 500.0
    shapes.append(quad("sky-light", "light", [(-S, H, -S), (S, H, -S), (S, H, S), (-S, H, S)], (0, -1, 0)))
    mats = {grey: {"albedo": (0.5, 0.5, 0.5), "radiance": None},
            "light": {"albedo": (0.0, 0.0, 0.0), "radiance": (0.01, 0.01, 0.01)}}
    cam = {"origin": (0.0, 2.5, 4.5), "target": (0.0, 0.2, 0.0), "up": (0.0, 1.0, 0.0),
           "yfov": math.radians(40.0), "aspect": 1.0, "znear": 1e-3, "zfar": 1e3}
    return {"name": "huge_dim_light", "shapes": shapes, "materials": mats, "camera": cam}


OCCLUDER_Y = 0.989
OCCLUDER_MARGIN = 0.01  # the occluder overhangs the light by this much on every side


@scene
def occluded_light():
    shapes = cornell_shapes()
    light = shape_by_name(shapes, "light")
    xs = [p[0] for p in light["vertices"]]
    zs = [p[2] for p in light["vertices"]]
    assert all(abs(p[1] - 0.99) < 1e-12 for p in light["vertices"])
    x0, x1 = min(xs) - OCCLUDER_MARGIN, max(xs) + OCCLUDER_MARGIN
    z0, z1 = min(zs) - OCCLUDER_MARGIN, max(zs) + OCCLUDER_MARGIN
    y = OCCLUDER_Y
    shapes.append(quad("occluder", "white", [(x0, y, z0), (x1, y, z0), (x1, y, z1), (x0, y, z1)], (0, -1, 0)))
    return {"name": "occluded_light", "shapes": shapes, "materials": cornell_materials(),
            "camera": cornell_camera()}


GRAZING_HEIGHT = 0.01
GRAZING_PITCH_DEG = 1.0
GRAZING_YFOV_DEG = 20.0
GRAZING_HALF_SIZE = 1000.0


@scene
def grazing_plane():
    S = GRAZING_HALF_SIZE
    shapes = [quad("plane", "grey", [(-S, 0, S), (S, 0, S), (S, 0, -S), (-S, 0, -S)], (0, 1, 0))]
    p = math.radians(GRAZING_PITCH_DEG)
    o = (0.0, GRAZING_HEIGHT, 0.0)
    cam = {"origin": o, "target": add(o, (0.0, -math.sin(p), -math.cos(p))), "up": (0.0, 1.0, 0.0),
           "yfov": math.radians(GRAZING_YFOV_DEG), "aspect": 1.0, "znear": 1e-3, "zfar": 1e4}
    return {"name": "grazing_plane", "shapes": shapes,
            "materials": {"grey": {"albedo": (0.5, 0.5, 0.5), "radiance": None}}, "camera": cam,
            "emitters_expected": 0}


def cornell_scaled(k, name):
    return {"name": name, "shapes": scaled(cornell_shapes(), k), "materials": cornell_materials(),
            "camera": cornell_camera(k)}


@scene
def cornell_scale_1em3():
    return cornell_scaled(1e-3, "cornell_scale_1e-3")


@scene
def cornell_scale_1e4():
    return cornell_scaled(1e4, "cornell_scale_1e4")


SLIVER_SEGMENTS = 200  # per edge: 2 x 200 = 400 fan triangles


@scene
def cornell_slivers():
    shapes = cornell_shapes()
    back = shape_by_name(shapes, "back")
    # The back wall (z = -1, facing +z) as a fan of 400 slivers from the corner (-1,-1,-1) to
    # 401 points along the top edge (left to right) and the right edge (top to bottom).
    z, n = -1.0, (0.0, 0.0, 1.0)
    C = (-1.0, -1.0, z)
    rim = [(-1.0 + 2.0 * i / SLIVER_SEGMENTS, 1.0, z) for i in range(SLIVER_SEGMENTS + 1)]
    rim += [(1.0, 1.0 - 2.0 * i / SLIVER_SEGMENTS, z) for i in range(1, SLIVER_SEGMENTS + 1)]
    back["vertices"] = [C] + rim
    back["normals"] = [n] * len(back["vertices"])
    # CCW seen from +z: centre, next rim point, this rim point.
    back["triangles"] = [(0, i + 2, i + 1) for i in range(len(rim) - 1)]
    assert len(back["triangles"]) == 2 * SLIVER_SEGMENTS

    # 50 degenerate triangles (exactly zero area in float32: repeated indices, coincident
    # vertices, collinear points on lines along which the float32 coordinates are exact).
    # Back wall: 10 that reuse the fan's vertices (repeated indices).
    for k in range(5):
        i = 1 + 37 * k
        back["degenerate"].update({len(back["triangles"]), len(back["triangles"]) + 1})
        back["triangles"] += [(0, i, i), (i, i, i)]
    # Floor (y = -1, +y): 10 collinear, along x, along z and along the diagonal.
    floor = shape_by_name(shapes, "floor")
    for k in range(10):
        t = -0.75 + 0.125 * k
        if k % 3 == 0:
            pts = [(-0.5, -1.0, t), (0.25, -1.0, t), (0.75, -1.0, t)]        # along x
        elif k % 3 == 1:
            pts = [(t, -1.0, -0.5), (t, -1.0, 0.0), (t, -1.0, 0.625)]       # along z
        else:
            pts = [(t, -1.0, t), (t + 0.125, -1.0, t + 0.125), (t + 0.25, -1.0, t + 0.25)]  # diagonal
        add_degenerate(floor, pts, (0, 1, 0), [(0, 1, 2)])
    # Red wall (x = -1, +x) and green wall (x = 1, -x): 5 each, collinear or two coincident points.
    for wall, x, nrm in (("red-wall", -1.0, (1, 0, 0)), ("green-wall", 1.0, (-1, 0, 0))):
        s = shape_by_name(shapes, wall)
        for k in range(5):
            y = -0.5 + 0.25 * k
            if k % 2 == 0:
                pts = [(x, y, -0.5), (x, y + 0.25, -0.25), (x, y + 0.5, 0.0)]
            else:
                pts = [(x, y, 0.5), (x, y, 0.5), (x, y + 0.25, 0.25)]
            add_degenerate(s, pts, nrm, [(0, 1, 2)])
    # The light's own primitive (emissive material): 20 degenerate triangles, on the light quad,
    # on the ceiling, on the back wall and on the floor. Keeping them in the light's primitive
    # keeps one emitter per shape; their area, and so their emitted power, is zero.
    light = shape_by_name(shapes, "light")
    for k in range(6):  # on the light quad itself (y = 0.99), collinear along x or z
        t = -0.125 + 0.0625 * k
        pts = [(-0.125, 0.99, t), (0.0, 0.99, t), (0.125, 0.99, t)] if k % 2 else \
              [(t, 0.99, -0.125), (t, 0.99, 0.0), (t, 0.99, 0.125)]
        add_degenerate(light, pts, (0, -1, 0), [(0, 1, 2)])
    for k in range(5):  # ceiling (y = 1): three coincident points
        p = (-0.75 + 0.375 * k, 1.0, 0.5)
        add_degenerate(light, [p, p, p], (0, -1, 0), [(0, 1, 2)])
    for k in range(5):  # back wall (z = -1): repeated index + collinear
        y = -0.75 + 0.25 * k
        add_degenerate(light, [(-0.5, y, -1.0), (0.5, y, -1.0)], (0, 0, 1), [(0, 0, 1)])
    for k in range(4):  # floor (y = -1): collinear along the diagonal, reversed order
        t = 0.25 + 0.125 * k
        add_degenerate(light, [(t + 0.25, -1.0, -t - 0.25), (t, -1.0, -t), (t + 0.125, -1.0, -t - 0.125)],
                       (0, 1, 0), [(0, 1, 2)])
    ndeg = sum(len(s["degenerate"]) for s in shapes)
    assert ndeg == 50, ndeg
    return {"name": "cornell_slivers", "shapes": shapes, "materials": cornell_materials(),
            "camera": cornell_camera()}


@scene
def cornell_coincident():
    shapes = cornell_shapes()
    shapes.append(copy_shape(shape_by_name(shapes, "floor"), "floor-copy"))
    shapes.append(copy_shape(shape_by_name(shapes, "small-box"), "small-box-copy"))
    return {"name": "cornell_coincident", "shapes": shapes, "materials": cornell_materials(),
            "camera": cornell_camera()}


HOLE = 0.1


@scene
def small_opening():
    w = "wall"
    c = (0.0, 0.0, 0.0)
    shapes = [
        quad("floor", w, [(-1, -1, 1), (1, -1, 1), (1, -1, -1), (-1, -1, -1)], (0, 1, 0)),
        quad("back", w, [(-1, -1, -1), (1, -1, -1), (1, 1, -1), (-1, 1, -1)], (0, 0, 1)),
        quad("front", w, [(1, -1, 1), (-1, -1, 1), (-1, 1, 1), (1, 1, 1)], (0, 0, -1)),
        quad("left", w, [(-1, -1, 1), (-1, -1, -1), (-1, 1, -1), (-1, 1, 1)], (1, 0, 0)),
        quad("right", w, [(1, -1, -1), (1, -1, 1), (1, 1, 1), (1, 1, -1)], (-1, 0, 0)),
    ]
    # Ceiling (y = 1, facing -y) with a HOLE x HOLE square hole at its centre, as 4 rectangles
    # (8 triangles) around the hole.
    h = HOLE / 2
    ceil = {"name": "ceiling", "material": w, "vertices": [], "normals": [], "triangles": [],
            "facing": ("dir", (0.0, -1.0, 0.0)), "degenerate": set()}
    # CCW seen from below: (x0,z0), (x1,z0), (x1,z1), (x0,z1) with x1 > x0, z1 > z0.
    for (x0, x1, z0, z1) in ((-1, 1, h, 1), (-1, 1, -1, -h), (-1, -h, -h, h), (h, 1, -h, h)):
        b = len(ceil["vertices"])
        ceil["vertices"] += [(x0, 1.0, z0), (x1, 1.0, z0), (x1, 1.0, z1), (x0, 1.0, z1)]
        ceil["normals"] += [(0.0, -1.0, 0.0)] * 4
        ceil["triangles"] += [(b, b + 1, b + 2), (b, b + 2, b + 3)]
    shapes.append(ceil)
    for s in shapes:
        if s["facing"][0] == "dir":
            # also: every wall faces into the cube
            s["facing_also"] = ("toward", c)
    cam = {"origin": (0.0, 0.2, 0.9), "target": (0.0, -1.0, 0.0), "up": (0.0, 1.0, 0.0),
           "yfov": math.radians(60.0), "aspect": 1.0, "znear": 1e-3, "zfar": 100.0}
    return {"name": "small_opening", "shapes": shapes,
            "materials": {w: {"albedo": (0.8, 0.8, 0.8), "radiance": None}}, "camera": cam,
            "emitters_expected": 0}


# ---------------------------------------------------------------------------
# Checks on shapes (float32 positions, as they will be stored)
# ---------------------------------------------------------------------------


def tri_normal(v, t):
    return cross(sub(v[t[1]], v[t[0]]), sub(v[t[2]], v[t[0]]))


def check_triangles(name, verts, norms, tris, degenerate, rules):
    """verts are float32-rounded positions. Returns (#non-degenerate, #degenerate, area)."""
    nd, area = 0, 0.0
    for k, t in enumerate(tris):
        where = (name, k, t)
        assert len(set(t)) == 3 or k in degenerate, ("repeated index", where)
        assert all(0 <= i < len(verts) for i in t), where
        fn = tri_normal(verts, t)
        if k in degenerate:
            assert fn == (0.0, 0.0, 0.0), ("meant to be degenerate but has area", where, fn)
            nd += 1
            continue
        a = length(fn)
        assert a > 0.0, ("unexpected degenerate triangle", where)
        area += 0.5 * a
        fn = mul(fn, 1.0 / a)
        for i in t:
            assert abs(length(norms[i]) - 1.0) < 1e-6, ("normal not unit", where)
            assert dot(fn, norms[i]) > 0.9999, ("winding disagrees with NORMAL", where, fn, norms[i])
        for rule in rules:
            check_facing(rule, fn, [verts[i] for i in t], where)
    return len(tris) - nd, nd, area


# ---------------------------------------------------------------------------
# glTF writer
# ---------------------------------------------------------------------------



def material_json(name, m):
    r, g, b = m["albedo"]
    out = {"name": name,
           "pbrMetallicRoughness": {"baseColorFactor": [r, g, b, 1.0], "metallicFactor": 0.0,
                                    "roughnessFactor": 1.0},
           # specularFactor 0: no glTF dielectric specular layer, exactly the Lambertian of the references
           "extensions": {"KHR_materials_specular": {"specularFactor": 0.0}},
           "doubleSided": False}
    if m["radiance"] is not None:
        L = m["radiance"]
        s = max(L)
        assert s > 0
        out["emissiveFactor"] = [c / s for c in L]
        assert max(out["emissiveFactor"]) == 1.0
        out["extensions"]["KHR_materials_emissive_strength"] = {"emissiveStrength": s}
        out["extras"] = {"radiance_rgb": list(L),
                         "note": "emissiveFactor * emissiveStrength = radiance (linear RGB); front side only"}
    return out


def build_gltf(sc):
    buf = bytearray()
    views, accessors, meshes, nodes = [], [], [], []
    mat_names = []
    for s in sc["shapes"]:
        if s["material"] not in mat_names:
            mat_names.append(s["material"])

    def add_view(data, target):
        while len(buf) % 4:
            buf.append(0)
        views.append({"buffer": 0, "byteOffset": len(buf), "byteLength": len(data), "target": target})
        buf.extend(data)
        return len(views) - 1

    def add_accessor(view, ctype, count, atype, vmin=None, vmax=None):
        a = {"bufferView": view, "componentType": ctype, "count": count, "type": atype}
        if vmin is not None:
            a["min"], a["max"] = vmin, vmax
        accessors.append(a)
        return len(accessors) - 1

    for s in sc["shapes"]:
        V, N, T = s["vertices"], s["normals"], s["triangles"]
        assert len(V) == len(N) and len(V) < 65536, s["name"]
        v32 = [f32v(v) for v in V]
        pmin = [min(v[k] for v in v32) for k in range(3)]
        pmax = [max(v[k] for v in v32) for k in range(3)]
        a_pos = add_accessor(add_view(b"".join(struct.pack("<3f", *v) for v in V), ARRAY_BUFFER),
                             FLOAT, len(V), "VEC3", pmin, pmax)
        a_nrm = add_accessor(add_view(b"".join(struct.pack("<3f", *n) for n in N), ARRAY_BUFFER),
                             FLOAT, len(N), "VEC3")
        a_idx = add_accessor(add_view(b"".join(struct.pack("<3H", *t) for t in T), ELEMENT_ARRAY_BUFFER),
                             UNSIGNED_SHORT, 3 * len(T), "SCALAR")
        meshes.append({"name": s["name"], "primitives": [{
            "attributes": {"POSITION": a_pos, "NORMAL": a_nrm}, "indices": a_idx,
            "material": mat_names.index(s["material"]), "mode": TRIANGLES}]})
        nodes.append({"name": s["name"], "mesh": len(meshes) - 1})
    while len(buf) % 4:
        buf.append(0)

    materials = [material_json(n, sc["materials"][n]) for n in mat_names]
    cam = sc["camera"]
    rotation = MC.look_at_quaternion(cam["origin"], cam["target"], cam["up"])
    nodes.append({"name": "camera", "camera": 0, "translation": list(cam["origin"]), "rotation": rotation})
    gltf = {
        "asset": {"version": "2.0", "generator": "ashlight assets/stability/make_scenes.py"},
        "scene": 0,
        "scenes": [{"name": sc["name"], "nodes": list(range(len(nodes)))}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
        "cameras": [{"name": "camera", "type": "perspective",
                     "perspective": {"yfov": cam["yfov"], "aspectRatio": cam["aspect"],
                                     "znear": cam["znear"], "zfar": cam["zfar"]}}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(buf),
                     "uri": DATA_PREFIX + base64.b64encode(bytes(buf)).decode("ascii")}],
    }
    gltf["extensionsUsed"] = (["KHR_materials_emissive_strength"] if any(
        "KHR_materials_emissive_strength" in m["extensions"] for m in materials) else []) + ["KHR_materials_specular"]
    return gltf


# ---------------------------------------------------------------------------
# Reading a written file back (for the checks)
# ---------------------------------------------------------------------------


def emissive_rgb(m):
    if "emissiveFactor" not in m:
        return None
    s = m.get("extensions", {}).get("KHR_materials_emissive_strength", {}).get("emissiveStrength", 1.0)
    return tuple(c * s for c in m["emissiveFactor"])


def verify(path, sc):
    """Check the written file against the scene's rules; return summary numbers."""
    g, meshes = read_meshes(path)
    assert list(meshes) == [s["name"] for s in sc["shapes"]]
    tot_tris = tot_deg = emit_tris = 0
    power = [0.0, 0.0, 0.0]
    lo, hi = [math.inf] * 3, [-math.inf] * 3
    for s in sc["shapes"]:
        P, Nn, T, mat = meshes[s["name"]]
        assert P == [f32v(v) for v in s["vertices"]], s["name"]
        assert T == [tuple(t) for t in s["triangles"]], s["name"]
        rules = [s["facing"]] + ([s["facing_also"]] if "facing_also" in s else [])
        good, deg, area = check_triangles(s["name"], P, Nn, T, s["degenerate"], rules)
        tot_tris += len(T)
        tot_deg += deg
        L = emissive_rgb(mat)
        if L is not None:
            assert abs(max(mat["emissiveFactor"]) - 1.0) < 1e-12
            emit_tris += good
            for k in range(3):
                power[k] += math.pi * area * L[k]
        for p in P:
            for k in range(3):
                lo[k], hi[k] = min(lo[k], p[k]), max(hi[k], p[k])
    assert (emit_tris == 0) == (sc.get("emitters_expected", 1) == 0), sc["name"]
    for m in g["materials"]:
        pb = m["pbrMetallicRoughness"]
        assert pb["metallicFactor"] == 0.0 and pb["roughnessFactor"] == 1.0 and m["doubleSided"] is False
        assert m["extensions"]["KHR_materials_specular"] == {"specularFactor": 0.0}
    return {"triangles": tot_tris, "degenerate": tot_deg, "emissive_triangles": emit_tris,
            "emitted_power_rgb": power, "bounds": (lo, hi)}


def check_same_as_cornell(path):
    """cornell_unit.gltf must hold exactly the geometry and materials of assets/cornell/cornell.gltf."""
    ref_path = os.path.join(CORNELL_DIR, "cornell.gltf")
    gr, ref = read_meshes(ref_path)
    gu, unit = read_meshes(path)
    assert list(ref) == list(unit), (list(ref), list(unit))
    for name in ref:
        P0, N0, T0, M0 = ref[name]
        P1, N1, T1, M1 = unit[name]
        assert (P0, N0, T0) == (P1, N1, T1), name
        for key in ("pbrMetallicRoughness", "emissiveFactor", "extensions", "doubleSided"):
            assert M0.get(key) == M1.get(key), (name, key)
    assert gr["cameras"][0]["perspective"] == gu["cameras"][0]["perspective"]
    cam = lambda g: [n for n in g["nodes"] if "camera" in n][0]
    assert cam(gr)["translation"] == cam(gu)["translation"] and cam(gr)["rotation"] == cam(gu)["rotation"]


# ---------------------------------------------------------------------------
# Analytic numbers (film conventions of the README: box filter, row 0 at the top,
# film point (u, v) -> camera ray normalize((2u-1) t a, (1-2v) t, -1), t = tan(yfov/2))
# ---------------------------------------------------------------------------

RES = (64, 64)


def clip_polygon(poly, x0, x1, y0, y1):
    """Sutherland-Hodgman clip of a convex polygon [(x, y)] to a rectangle."""
    def clip(pts, inside, cut):
        out = []
        for i, p in enumerate(pts):
            q = pts[i - 1]
            if inside(p):
                if not inside(q):
                    out.append(cut(q, p))
                out.append(p)
            elif inside(q):
                out.append(cut(q, p))
        return out

    def cx(xc):
        return lambda a, b: (xc, a[1] + (b[1] - a[1]) * (xc - a[0]) / (b[0] - a[0]))

    def cy(yc):
        return lambda a, b: (a[0] + (b[0] - a[0]) * (yc - a[1]) / (b[1] - a[1]), yc)

    for inside, cut in ((lambda p: p[0] >= x0, cx(x0)), (lambda p: p[0] <= x1, cx(x1)),
                        (lambda p: p[1] >= y0, cy(y0)), (lambda p: p[1] <= y1, cy(y1))):
        if not poly:
            break
        poly = clip(poly, inside, cut)
    return poly


def polygon_area(poly):
    return 0.5 * abs(sum(poly[i - 1][0] * p[1] - p[0] * poly[i - 1][1] for i, p in enumerate(poly)))


def tiny_light_direct_pixels():
    """Expected directly-seen emission of the tiny light, per pixel: radiance x (area of the
    light's image inside the pixel) / (pixel area). Exact: a planar quad projects to a quad and
    the radiance is uniform. The camera of the Cornell box has no rotation."""
    sc = tiny_light()
    light = shape_by_name(sc["shapes"], "light")
    L = sc["materials"]["light"]["radiance"]
    cam = sc["camera"]
    assert MC.look_at_quaternion(cam["origin"], cam["target"], cam["up"]) == [0.0, 0.0, 0.0, 1.0]
    t, a = math.tan(cam["yfov"] / 2), RES[0] / RES[1]
    W, H = RES
    quad_px = []
    for p in light["vertices"]:
        c = sub(f32v(p), cam["origin"])
        x, y = c[0] / -c[2] / (t * a), c[1] / -c[2] / t
        quad_px.append(((x + 1) / 2 * W, (1 - y) / 2 * H))  # film position in pixel units
    out = []
    for j in range(int(min(q[1] for q in quad_px)), int(max(q[1] for q in quad_px)) + 1):
        for i in range(int(min(q[0] for q in quad_px)), int(max(q[0] for q in quad_px)) + 1):
            poly = clip_polygon(quad_px, i, i + 1, j, j + 1)
            area = polygon_area(poly) if len(poly) >= 3 else 0.0
            if area > 0:
                out.append({"x": i, "y": j, "covered_fraction": area,
                            "direct_emission_rgb": [c * area for c in L]})
    return out


def grazing_rows():
    """Analytic grazing_plane image: sky 1 above the plane's edge, plane 0.5 below (a plane
    point sees the whole upper hemisphere of sky: radiance = albedo x 1).

    Camera-space ray (x, y, -1), pitch p down: world d = (x, y cos p - sin p, -(y sin p + cos p)).
    It hits the plane within |X|, |Z| <= S iff -d_y >= (h / S) max(|d_x|, |d_z|); here |d_x| <=
    tan(10 deg) < |d_z| always, so the condition is y <= tan(p - atan(h / S)) for every column:
    the edge of the plane is a horizontal line in the image, 1e-5 rad (0.002 px) below the
    true horizon."""
    p, t = math.radians(GRAZING_PITCH_DEG), math.tan(math.radians(GRAZING_YFOV_DEG) / 2)
    assert t < 1.0 / math.tan(p) and t * RES[0] / RES[1] < math.cos(p) - t * math.sin(p)  # |d_x| < |d_z|
    y_edge = math.tan(p - math.atan(GRAZING_HEIGHT / GRAZING_HALF_SIZE))
    v = (1 - y_edge / t) / 2 * RES[1]  # film row coordinate of the plane's edge
    row = int(v)
    f_sky = v - row
    values = [1.0] * row + [f_sky * 1.0 + (1 - f_sky) * 0.5] + [0.5] * (RES[1] - row - 1)
    return {"sky": 1.0, "plane": 0.5, "horizon_row": row, "horizon_row_sky_fraction": f_sky,
            "horizon_row_value": values[row], "image_mean": sum(values) / RES[1],
            "note": "rows 0..%d = 1, row %d = %.6f (sky above row coordinate %.6f), rows %d..%d = 0.5, "
                    "every channel" % (row - 1, row, values[row], v, row + 1, RES[1] - 1)}


def view_factor_parallel_rect(h, x0, x1, z0, z1):
    """Differential-area-to-parallel-rectangle view factor for a point at the origin facing the
    rectangle [x0,x1] x [z0,z1] at height h (x0 < 0 < x1, z0 < 0 < z1): four corner rectangles,
    F = sum 1/(2 pi) [X/sqrt(1+X^2) atan(Y/sqrt(1+X^2)) + Y/sqrt(1+Y^2) atan(X/sqrt(1+Y^2))]."""
    def corner(a, b):
        X, Y = a / h, b / h
        return (X / math.sqrt(1 + X * X) * math.atan(Y / math.sqrt(1 + X * X))
                + Y / math.sqrt(1 + Y * Y) * math.atan(X / math.sqrt(1 + Y * Y))) / (2 * math.pi)
    return sum(corner(a, b) for a in (-x0, x1) for b in (-z0, z1))


def camera_project(cam, p):
    """World point -> film position in pixel units (x right, y down)."""
    f = normalize(sub(cam["target"], cam["origin"]))
    zc = mul(f, -1.0)
    xc = normalize(cross(cam["up"], zc))
    yc = cross(zc, xc)
    d = sub(p, cam["origin"])
    c = (dot(d, xc), dot(d, yc), dot(d, zc))
    t, a = math.tan(cam["yfov"] / 2), RES[0] / RES[1]
    return ((c[0] / -c[2] / (t * a) + 1) / 2 * RES[0], (1 - c[1] / -c[2] / t) / 2 * RES[1])


def inside_convex(poly, q):
    s = [(b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0]) for a, b in zip(poly, poly[1:] + poly[:1])]
    return all(v > 0 for v in s) or all(v < 0 for v in s)


def huge_dim_box_top():
    """The box top of huge_dim_light sees nothing but the light above it (and black beyond), so
    its radiance is exactly albedo x L x F (one bounce), F = its view factor to the light quad.
    Returns the value and the pixels whose whole footprint lies inside the top face's image."""
    sc = huge_dim_light()
    box = shape_by_name(sc["shapes"], "box")
    light = shape_by_name(sc["shapes"], "sky-light")
    top = [v for v in box["vertices"][:4]]
    assert all(abs(v[1] - top[0][1]) < 1e-12 for v in top)
    hy = light["vertices"][0][1] - top[0][1]
    c = centroid(top)
    lx = [v[0] - c[0] for v in light["vertices"]]
    lz = [v[2] - c[2] for v in light["vertices"]]
    F = view_factor_parallel_rect(hy, min(lx), max(lx), min(lz), max(lz))
    albedo = sc["materials"]["grey"]["albedo"][0]
    L = sc["materials"]["light"]["radiance"][0]
    img = [camera_project(sc["camera"], v) for v in top]
    pixels = [[i, j] for j in range(RES[1]) for i in range(RES[0])
              if all(inside_convex(img, (i + dx, j + dy)) for dx in (0, 1) for dy in (0, 1))]
    return {"box_top_radiance": albedo * L * F, "view_factor": F, "box_top_pixels": pixels,
            "note": "pixels [x, y] that see only the box top, whose radiance is albedo x L x F exactly "
                    "(it sees only the light); the floor away from the box is slightly below it"}


# ---------------------------------------------------------------------------
# manifest.json
# ---------------------------------------------------------------------------

ASHLIGHT_BASE = ["--res", "%dx%d" % RES, "--max-depth", "8", "--rr-depth", "5"]
MITSUBA_BASE = ["--res", "%dx%d" % RES, "--max-depth", "8", "--rr-depth", "5", "--moments", "--no-png"]

# name: (seed, spp, background, integrator, stresses, expected, compare_to)
MANIFEST = {
    "cornell_unit": (0, 16384, None, "path",
        "nothing: the unit Cornell box (the geometry of assets/cornell/cornell.gltf), the common reference",
        "equals its own reference; the scale, sliver and coincident scenes must equal it", "self"),
    "tiny_light": (1000, 16384, None, "path",
        "a 4.6e-4 x 3.8e-4 light of radiance 1.8e7 (same power as the unit light): NEE pdf conversion "
        "with a tiny area and huge radiance, float precision of points on the light; BSDF-sampled hits "
        "and camera hits of the light almost never happen",
        "equals its own reference except the 2 pixels that see the light directly (hot_pixels: "
        "expected value = reference pixel without the direct term + direct_emission_rgb; no renderer "
        "converges them, leave them out); near-point-light lighting, a little different from cornell_unit",
        "self"),
    "huge_dim_light": (2000, 16384, None, "path",
        "a 1000 x 1000 emitter of radiance 0.01 at height 50 over a 4 x 4 floor (albedo 0.5) with a box: "
        "uniform area sampling of a huge light puts most NEE samples far away (high variance, large "
        "1/pdf and r^2); floor irradiance ~ 0.99 pi 0.01, floor radiance ~ 0.00496 away from the box",
        "equals its own reference", "self"),
    "occluded_light": (3000, 262144, None, "path_exact_shadow",
        "the unit box with a white one-sided occluder 1e-3 below the light (light y=0.99, occluder "
        "y=0.989, 0.01 larger on every side): every NEE shadow ray from the room is blocked except from "
        "points that see the light through the 1e-3 gap at grazing angles (a band on the walls just under "
        "the ceiling); tests shadow-ray end epsilons (Mitsuba's own `path` leaks through the occluder "
        "here: rendered with render_ref_exact_shadow.py) and offsets; the image is ~7500x darker than "
        "cornell_unit",
        "equals its own reference (noisy: compare the image mean or 4x4 block means)", "self"),
    "grazing_plane": (4000, 16384, 1.0, "path",
        "a 2000 x 2000 plane seen from height 0.01, 1 degree below the horizon, yfov 20: hits at up to "
        "1000 units at grazing angles (t precision, self-intersection of the bounce ray with the plane), "
        "lit by a constant background 1",
        "analytic: plane pixels 0.5, sky 1, the horizon row mixed (see analytic)", "analytic"),
    "cornell_scale_1e-3": (5000, 16384, None, "path",
        "the unit box with every position (and the camera, znear, zfar) x 1e-3: absolute epsilons",
        "equals cornell_unit (radiance is scale-invariant); Mitsuba's own reference of this scene is "
        "biased (absolute ray-offset floor), compare with cornell_unit", "cornell_unit"),
    "cornell_scale_1e4": (6000, 16384, None, "path",
        "the unit box with every position (and the camera, znear, zfar) x 1e4: absolute epsilons, "
        "float precision of large coordinates",
        "equals cornell_unit", "cornell_unit"),
    "cornell_slivers": (7000, 16384, None, "path",
        "the back wall as a fan of 400 slivers from one corner (shared edges hit by many rays, apex "
        "angles down to 0.004 rad) plus 50 zero-area triangles (repeated indices, coincident and "
        "collinear vertices) on the walls, 20 of them in the light's emissive primitive: watertight "
        "traversal, NaN-free normals, zero-area emitters in the emitter table",
        "equals cornell_unit", "cornell_unit"),
    "cornell_coincident": (8000, 16384, None, "path",
        "the floor and the short box duplicated exactly (coincident faces, same material): "
        "ties in the closest hit, self-intersection with the twin surface",
        "equals cornell_unit", "cornell_unit"),
    "small_opening": (9000, 262144, 10.0, "path",
        "a closed room (cube [-1,1]^3, one-sided inward walls, albedo 0.8, no emitter) lit by a constant "
        "background 10 through a 0.1 x 0.1 hole in the ceiling: background NEE almost always blocked, "
        "long paths that must escape through the hole; the camera looks at the floor below the hole",
        "equals its own reference (very noisy: compare the image mean or 4x4 block means)", "self"),
}


REFERENCE_NOTES = {
    "cornell_scale_1e-3": "BIASED, do not use as the truth: Mitsuba offsets every spawned ray by an absolute "
                          "(1 + max|p|) * 8.9e-5, 4.5% of this box's half-size; its image mean is 1.3% (36 SE) "
                          "above cornell_unit's. Compare this scene with cornell_unit's reference.",
    "occluded_light": "Rendered with render_ref_exact_shadow.py (Mitsuba's path with full-length shadow rays): "
                      "Mitsuba's own path integrator stops shadow rays 8.9e-4 * dist short of the light, sees the "
                      "light through the occluder from everything lower than y ~ -0.13, and renders this scene "
                      "~1700x too bright.",
    "tiny_light": "The two hot_pixels got no camera hit on the light in 16384 spp (expected 0.19 hits each); "
                  "their reference values are the ceiling alone.",
}


def manifest():
    scenes = {}
    for fn in SCENES:
        name = fn()["name"]
        seed, spp, bg, integ, stresses, expected, compare_to = MANIFEST[name]
        ash = list(ASHLIGHT_BASE)
        mit = list(MITSUBA_BASE) + ["--spp", str(spp), "--seed", str(seed)]
        if bg is not None:
            ash += ["--background", "%g,%g,%g" % (bg, bg, bg)]
            mit += ["--constant-env", "%g" % bg]
        rec = {
            "file": name + ".gltf",
            "resolution": list(RES),
            "ashlight_args": ash,
            "reference": "refs/%s.exr" % name,
            "reference_var": "refs/%s_var.exr" % name,
            "reference_meta": "refs/%s.json" % name,
            "mitsuba": {
                "script": "assets/stability/render_ref_exact_shadow.py" if integ == "path_exact_shadow"
                          else "../shared/peers/mitsuba/render_ref.py",
                "integrator": integ, "variant": "llvm_ad_rgb", "spp": spp, "seed": seed,
                "passes": 16, "args": mit,
            },
            "stresses": stresses,
            "expected": expected,
            "compare_to": compare_to,
        }
        if name in REFERENCE_NOTES:
            rec["reference_note"] = REFERENCE_NOTES[name]
        if name == "tiny_light":
            rec["hot_pixels"] = tiny_light_direct_pixels()
        if name == "grazing_plane":
            rec["analytic"] = grazing_rows()
        if name == "huge_dim_light":
            # Not "analytic": that key holds grazing_plane's row model (tests/stability.rs reads it).
            rec["analytic_box_top"] = huge_dim_box_top()
        scenes[name] = rec
    return {
        "about": "ashlight stability suite: small glTF scenes built where sampling methods fail, each "
                 "with a Mitsuba 3.9.1 reference (llvm_ad_rgb, box filter, max_depth 8, rr_depth 5, 16 "
                 "passes with seeds seed..seed+15, variance of the mean in *_var.exr). Written by "
                 "make_scenes.py; references made by make_references.sh. File paths are relative to "
                 "this folder, mitsuba.script to the repository root; ashlight_args are to be given after `ashlight render FILE` (add --spp).",
        "scenes": scenes,
    }


def main():
    outdir = sys.argv[1] if len(sys.argv) > 1 else HERE
    os.makedirs(outdir, exist_ok=True)
    unit_power = None
    print("%-20s %6s %5s %8s %9s  %-28s %s" % ("scene", "tris", "degen", "emitTris", "bytes",
                                                "emitted power RGB (W)", "bounds min .. max"))
    for fn in SCENES:
        sc = fn()
        path = os.path.join(outdir, sc["name"] + ".gltf")
        gltf = build_gltf(sc)
        with open(path, "w") as fh:
            json.dump(gltf, fh, separators=(",", ":"))
            fh.write("\n")
        r = verify(path, sc)
        if sc["name"] == "cornell_unit":
            check_same_as_cornell(path)
            unit_power = r["emitted_power_rgb"]
        if sc["name"] in ("tiny_light", "occluded_light", "cornell_slivers", "cornell_coincident"):
            # Same emitted power as the unit box (tiny_light: area x 1e-6, radiance x 1e6).
            for a, b in zip(r["emitted_power_rgb"], unit_power):
                assert abs(a / b - 1.0) < 1e-4, (sc["name"], a, b)
        lo, hi = r["bounds"]
        fmt = lambda v: "(" + ", ".join("%.4g" % c for c in v) + ")"
        print("%-20s %6d %5d %8d %9d  %-28s %s .. %s" % (
            sc["name"], r["triangles"], r["degenerate"], r["emissive_triangles"], os.path.getsize(path),
            fmt(r["emitted_power_rgb"]), fmt(lo), fmt(hi)))
    print("all windings, facings, degenerate triangles and the cornell_unit == assets/cornell/cornell.gltf "
          "check passed")
    mpath = os.path.join(outdir, "manifest.json")
    with open(mpath, "w") as fh:
        json.dump(manifest(), fh, indent=1)
        fh.write("\n")
    print("wrote %s" % mpath)
    for hp in manifest()["scenes"]["tiny_light"]["hot_pixels"]:
        print("tiny_light: pixel (x=%d, y=%d) sees %.4g of the light: direct emission %s"
              % (hp["x"], hp["y"], hp["covered_fraction"], ["%.4g" % c for c in hp["direct_emission_rgb"]]))
    print("grazing_plane analytic: %s, image mean %.6f" % (grazing_rows()["note"], grazing_rows()["image_mean"]))
    bt = huge_dim_box_top()
    print("huge_dim_light analytic: box top radiance %.7f (view factor %.6f) in %d pixels"
          % (bt["box_top_radiance"], bt["view_factor"], len(bt["box_top_pixels"])))


if __name__ == "__main__":
    main()
