#!/usr/bin/env python3
"""Generate assets/specular/*.gltf: the unit Cornell box with a perfect mirror and a glass sphere.

Scenes (see README.md and manifest.json):
  cornell_mirror_glass  the tall box is a perfect mirror, the short box is replaced by a solid
                        glass sphere (radius 0.3, ior 1.5) resting on the floor where it stood
  cornell_mirror        the mirror only (the short box stays, white Lambertian)
  cornell_glass         the glass sphere only (the tall box stays, white Lambertian)
  kajiya                Kajiya 1986: a caustic through glass and colour bleeding. The same glass
                        sphere floats 0.15 above the floor at (0.3, -0.55, 0.3) and focuses a light of
                        a quarter of cornell's area at 4x the radiance (the same power) into a small
                        bright spot on the floor; the tall box is a saturated blue Lambertian; the
                        short box is removed

Walls, light, camera and the kept boxes are exactly those of assets/cornell/make_cornell.py
(imported, so there is one copy of the numbers), and checked against assets/cornell/cornell.gltf.

Materials:
  white/green/red/light  Lambertian as in cornell.gltf (metallic 0, roughness 1, and
                         KHR_materials_specular specularFactor 0: no glTF specular layer)
  blue/small-light       (kajiya) the same kind of Lambertian: albedo (0.05, 0.12, 0.75); the white
                         albedo with radiance 4x cornell's
  mirror                 baseColorFactor [1,1,1,1], metallic 1, roughness 0: glTF's Schlick
                         Fresnel with F0 = 1 is exactly 1, i.e. a perfect mirror (Mitsuba
                         `conductor`, material none, specular_reflectance 1)
  glass                  baseColorFactor 1, metallic 0, roughness 0, KHR_materials_transmission 1,
                         KHR_materials_ior 1.5, KHR_materials_volume thicknessFactor 0.6 (a SOLID
                         dielectric, no attenuation): Mitsuba `dielectric`, int_ior 1.5, ext_ior 1

The sphere is a class-I geodesic icosphere of frequency 14 (20 * 14^2 = 3920 triangles,
1962 vertices): every icosahedron face is cut into 14^2 triangles and the points are pushed onto
the sphere. One icosahedron vertex is the bottom pole, so the sphere touches the floor (y = -1)
in exactly one vertex. Vertex NORMALs are the exact sphere normals (smooth shading).

Every triangle is checked on the data read back from the written file: CCW face normal agrees with
the NORMALs (flat shapes: dot > 0.9999; the sphere: dot > 0.998, its facets are 4.5 deg wide) and
faces where it must (into the room, out of the boxes and the sphere, the light down); the sphere is
a closed, consistently oriented 2-manifold, every vertex lies at radius 0.3 (float32), its normals
are the radial directions, nothing of it is below the floor, and it clears the walls and the
tall box.

Usage (from the repository root):
    python3 assets/specular/make_scenes.py [OUTPUT_DIR]     (default: this script's folder)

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

sub, dot, cross, length, normalize, f32 = MC.sub, MC.dot, MC.cross, MC.length, MC.normalize, MC.f32
add, mul, f32v, centroid = MC.add, MC.mul, MC.f32v, MC.centroid
read_meshes, check_facing = MC.read_meshes, MC.check_facing
FLOAT, UNSIGNED_SHORT, ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER, TRIANGLES = (
    MC.FLOAT, MC.UNSIGNED_SHORT, MC.ARRAY_BUFFER, MC.ELEMENT_ARRAY_BUFFER, MC.TRIANGLES)
DATA_PREFIX = MC.DATA_PREFIX




# ---------------------------------------------------------------------------
# Numbers
# ---------------------------------------------------------------------------

SPHERE_RADIUS = 0.3
SPHERE_FREQUENCY = 14  # geodesic frequency: 20 f^2 triangles, 10 f^2 + 2 vertices
GLASS_IOR = 1.5
GLASS_THICKNESS = 2 * SPHERE_RADIUS  # KHR_materials_volume thicknessFactor (the diameter)
FLOOR_Y = -1.0


def short_box_footprint_centre():
    """Centre of the short box's bottom face (its first 4 vertices, y = -1)."""
    (box,) = [s for s in MC.SHAPES if s["name"] == "small-box"]
    bottom = box["vertices"][:4]
    assert all(v[1] == FLOOR_Y for v in bottom)
    return centroid(bottom)


_c = short_box_footprint_centre()
SPHERE_CENTRE = (round(_c[0], 12), round(FLOOR_Y + SPHERE_RADIUS, 12), round(_c[2], 12))  # (0.335, -0.7, 0.38)
assert abs(SPHERE_CENTRE[0] - 0.335) < 1e-9 and abs(SPHERE_CENTRE[2] - 0.38) < 1e-9, SPHERE_CENTRE

# Materials (pbrMetallicRoughness + extensions), by name.
MIRROR = {"kind": "mirror"}
GLASS = {"kind": "glass"}


# ---------------------------------------------------------------------------
# Shapes: name, material, vertices, normals, triangles, facing, smooth
#   facing: ("dir", n) | ("toward", p) | ("away", p), as in assets/stability/make_scenes.py
#   smooth: vertex normals are interpolated (the sphere); flat shapes must match them exactly
# ---------------------------------------------------------------------------


def cornell_shapes():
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
            "facing": facing, "smooth": False,
        })
    return out


def icosahedron():
    """Unit icosahedron with vertices at the poles (0, +-1, 0) and two rings of 5 at latitude
    +-atan(1/2), the lower ring turned by 36 deg. Returns (vertices, faces)."""
    lat = math.atan(0.5)
    top, bottom = (0.0, 1.0, 0.0), (0.0, -1.0, 0.0)
    upper = [(math.cos(lat) * math.cos(2 * math.pi * k / 5), math.sin(lat),
              math.cos(lat) * math.sin(2 * math.pi * k / 5)) for k in range(5)]
    lower = [(math.cos(lat) * math.cos(2 * math.pi * (k + 0.5) / 5), -math.sin(lat),
              math.cos(lat) * math.sin(2 * math.pi * (k + 0.5) / 5)) for k in range(5)]
    V = [top] + upper + lower + [bottom]  # 0, 1..5, 6..10, 11
    U = lambda k: 1 + k % 5  # noqa: E731
    L = lambda k: 6 + k % 5  # noqa: E731
    F = []
    for k in range(5):
        F.append((0, U(k), U(k + 1)))
        F.append((U(k), L(k), U(k + 1)))
        F.append((U(k + 1), L(k), L(k + 1)))
        F.append((11, L(k + 1), L(k)))
    # Orient every face outwards (CCW seen from outside).
    out = []
    for a, b, c in F:
        if dot(cross(sub(V[b], V[a]), sub(V[c], V[a])), centroid([V[a], V[b], V[c]])) < 0:
            b, c = c, b
        out.append((a, b, c))
    return V, out


def geodesic_sphere(name, material, centre, radius, freq, on_floor=True):
    """Class-I geodesic sphere: each icosahedron face (a, b, c) is cut into freq^2 triangles.
    A point is named by its barycentric weights on the icosahedron's corners (weights summing to
    freq), so points on shared edges and corners are one vertex, computed once."""
    IV, IF = icosahedron()
    index, unit = {}, []

    def vid(weights):  # weights: {corner: w}, sum w = freq
        key = tuple(sorted((c, w) for c, w in weights.items() if w))
        if key not in index:
            p = (0.0, 0.0, 0.0)
            for c, w in key:
                p = add(p, mul(IV[c], w / freq))
            index[key] = len(unit)
            unit.append(normalize(p))
        return index[key]

    tris = []
    for a, b, c in IF:
        P = lambda i, j: vid({a: freq - i - j, b: i, c: j})  # noqa: E731  (i along ab, j along ac)
        for i in range(freq):
            for j in range(freq - i):
                tris.append((P(i, j), P(i + 1, j), P(i, j + 1)))
                if i + j < freq - 1:
                    tris.append((P(i + 1, j), P(i + 1, j + 1), P(i, j + 1)))
    assert len(unit) == 10 * freq * freq + 2 and len(tris) == 20 * freq * freq
    verts = [add(centre, mul(u, radius)) for u in unit]
    if on_floor:
        # The bottom pole exactly on the floor (float64 -0.7 - 0.3 need not be -1 exactly).
        (bottom,) = [k for k, u in enumerate(unit) if u == (0.0, -1.0, 0.0)]
        assert abs(verts[bottom][1] - FLOOR_Y) < 1e-12
        verts[bottom] = (verts[bottom][0], FLOOR_Y, verts[bottom][2])
    return {"name": name, "material": material, "vertices": verts, "normals": list(unit),
            "triangles": tris, "facing": ("away", tuple(centre)), "smooth": True,
            "sphere": (tuple(centre), radius, on_floor)}


def shape_by_name(shapes, name):
    (s,) = [s for s in shapes if s["name"] == name]
    return s


def with_mirror(shapes):
    shape_by_name(shapes, "large-box")["material"] = "mirror"
    return shapes


def with_glass(shapes):
    k = [s["name"] for s in shapes].index("small-box")
    shapes[k] = geodesic_sphere("glass-sphere", "glass", SPHERE_CENTRE, SPHERE_RADIUS, SPHERE_FREQUENCY)
    return shapes


# ---------------------------------------------------------------------------
# kajiya: caustics through glass and colour bleeding (Kajiya 1986, "The rendering equation")
# ---------------------------------------------------------------------------

# The light: cornell's quad shrunk about its centre to half its sides (a quarter of the area) at 4x
# the radiance, so it emits the same power from a smaller source (a sharper caustic and shadows).
KAJIYA_LIGHT_SHRINK = 0.5
KAJIYA_RADIANCE = tuple(4.0 * c for c in MC.LIGHT_RADIANCE)  # (73.548, 55.9492, 27.01428)
# The glass sphere: the same sphere and material as in cornell_glass, floating 0.15 above the floor,
# front right. A ball lens of ior 1.5 has its paraxial focus 1.5 r = 0.45 from its centre; the small
# light, 1.60 away, has its paraxial image 0.63 beyond the centre, and the floor is 0.47 beyond it
# along the line from the light, where the ball's strong spherical aberration makes the smallest,
# brightest spot (a light tracer gave the highest peak irradiance for centre heights near -0.55).
# The caustic lands on the floor near (0.39, -1, 0.39), inside the sphere's shadow and below the
# sphere as the camera sees it.
KAJIYA_SPHERE_RADIUS = SPHERE_RADIUS  # so the glass material (thickness = diameter) is the same
KAJIYA_SPHERE_CENTRE = (0.3, -0.55, 0.3)
# The tall box, strongly saturated blue (the walls are red and green, the light orange): its
# colour bleeds onto the white floor and back wall beside it.
KAJIYA_BLUE = (0.05, 0.12, 0.75)


def kajiya_shapes():
    shapes = cornell_shapes()
    light = shape_by_name(shapes, MC.LIGHT_SHAPE)
    c = centroid(light["vertices"])
    light["name"] = light["material"] = "small-light"
    light["vertices"] = [tuple(round(c[k] + KAJIYA_LIGHT_SHRINK * (v[k] - c[k]), 12) for k in range(3))
                         for v in light["vertices"]]
    shape_by_name(shapes, "large-box")["material"] = "blue"
    k = [s["name"] for s in shapes].index("small-box")
    shapes[k] = geodesic_sphere("glass-sphere", "glass", KAJIYA_SPHERE_CENTRE, KAJIYA_SPHERE_RADIUS,
                                SPHERE_FREQUENCY, on_floor=False)
    return shapes


SCENES = {
    "cornell_mirror_glass": lambda: with_glass(with_mirror(cornell_shapes())),
    "cornell_mirror": lambda: with_mirror(cornell_shapes()),
    "cornell_glass": lambda: with_glass(cornell_shapes()),
    "kajiya": kajiya_shapes,
}

# Exactly the materials (in file order) and extensionsUsed of each scene (checked by verify()).
_EXT_GLASS = ["KHR_materials_emissive_strength", "KHR_materials_ior", "KHR_materials_specular",
              "KHR_materials_transmission", "KHR_materials_volume"]
EXPECTED_MATERIALS = {
    "cornell_mirror_glass": (["white", "green", "red", "glass", "mirror", "light"], _EXT_GLASS),
    "cornell_mirror": (["white", "green", "red", "mirror", "light"],
                       ["KHR_materials_emissive_strength", "KHR_materials_specular"]),
    "cornell_glass": (["white", "green", "red", "glass", "light"], _EXT_GLASS),
    "kajiya": (["white", "green", "red", "glass", "blue", "small-light"], _EXT_GLASS),
}


# ---------------------------------------------------------------------------
# glTF writer (the layout of assets/stability/make_scenes.py)
# ---------------------------------------------------------------------------



# glTF's non-metal has an F0 = 0.04 GGX specular layer over the diffuse; KHR_materials_specular with
# specularFactor 0 removes it, leaving exactly the Lambertian of the references. Every Lambertian
# material carries it, as in ../cornell/make_cornell.py (checked against cornell.gltf's materials).
NO_SPECULAR_LAYER = {"KHR_materials_specular": {"specularFactor": 0.0}}
# Lambertian materials: name -> (albedo, emitted radiance or None). white, green, red and light are
# cornell.gltf's.
LAMBERTIAN = {
    "white": (MC.MATERIALS["white"], None),
    "green": (MC.MATERIALS["green"], None),
    "red": (MC.MATERIALS["red"], None),
    "light": (MC.MATERIALS[MC.LIGHT_REFLECTANCE], MC.LIGHT_RADIANCE),
    "blue": (KAJIYA_BLUE, None),  # kajiya
    "small-light": (MC.MATERIALS[MC.LIGHT_REFLECTANCE], KAJIYA_RADIANCE),  # kajiya
}


def material_json(name):
    if name in LAMBERTIAN:
        rgb, L = LAMBERTIAN[name]
        out = {"name": name,
               "pbrMetallicRoughness": {"baseColorFactor": [rgb[0], rgb[1], rgb[2], 1.0],
                                        "metallicFactor": 0.0, "roughnessFactor": 1.0},
               "extensions": dict(NO_SPECULAR_LAYER),
               "doubleSided": False}
        if L is not None:
            s = max(L)
            out["emissiveFactor"] = [c / s for c in L]
            out["extensions"] = {"KHR_materials_emissive_strength": {"emissiveStrength": s}, **NO_SPECULAR_LAYER}
            out["extras"] = {"radiance_rgb": list(L),
                             "note": "emissiveFactor * emissiveStrength = radiance (linear RGB); front side only"}
        return out
    if name == "mirror":
        return {"name": "mirror",
                "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 1.0,
                                         "roughnessFactor": 0.0},
                "doubleSided": False,
                "extras": {"note": "perfect mirror: glTF metal with F0 = baseColor = 1, Schlick F = 1 at every "
                                   "angle; roughness 0 = delta reflection"}}
    if name == "glass":
        return {"name": "glass",
                "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0,
                                         "roughnessFactor": 0.0},
                "extensions": {
                    "KHR_materials_transmission": {"transmissionFactor": 1.0},
                    "KHR_materials_ior": {"ior": GLASS_IOR},
                    "KHR_materials_volume": {"thicknessFactor": GLASS_THICKNESS},
                },
                "doubleSided": False,
                "extras": {"note": "solid smooth dielectric, ior 1.5 inside / 1 outside, no attenuation "
                                   "(KHR_materials_volume without attenuationDistance); the back side is the "
                                   "glass-to-air interface, not black"}}
    raise AssertionError(name)


def build_gltf(name, shapes):
    buf = bytearray()
    views, accessors, meshes, nodes = [], [], [], []
    mat_names = []
    for s in shapes:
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

    for s in shapes:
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

    materials = [material_json(n) for n in mat_names]
    used = sorted({e for m in materials for e in m.get("extensions", {})})
    rotation = MC.look_at_quaternion(MC.CAMERA_ORIGIN, MC.CAMERA_TARGET, MC.CAMERA_UP)
    nodes.append({"name": "camera", "camera": 0, "translation": list(MC.CAMERA_ORIGIN), "rotation": rotation})
    gltf = {
        "asset": {"version": "2.0", "generator": "ashlight assets/specular/make_scenes.py"},
        "extensionsUsed": used,
        "scene": 0,
        "scenes": [{"name": name, "nodes": list(range(len(nodes)))}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
        "cameras": [{"name": "camera", "type": "perspective",
                     "perspective": {"yfov": math.radians(MC.CAMERA_FOV_DEG), "aspectRatio": MC.CAMERA_ASPECT,
                                     "znear": MC.CAMERA_ZNEAR, "zfar": MC.CAMERA_ZFAR}}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(buf),
                     "uri": DATA_PREFIX + base64.b64encode(bytes(buf)).decode("ascii")}],
    }
    return gltf


# ---------------------------------------------------------------------------
# Reading a written file back, and the checks
# ---------------------------------------------------------------------------


SMOOTH_MIN_DOT = 0.998  # face normal . vertex normal on the sphere (worst is ~0.9988 at f = 14)


def check_triangles(name, verts, norms, tris, rule, smooth):
    """verts: float32 positions. Returns (area, worst face.vertex normal dot)."""
    area, worst = 0.0, 1.0
    for k, t in enumerate(tris):
        where = (name, k, t)
        assert len(set(t)) == 3, ("repeated index", where)
        fn = cross(sub(verts[t[1]], verts[t[0]]), sub(verts[t[2]], verts[t[0]]))
        a = length(fn)
        assert a > 0.0, ("degenerate triangle", where)
        area += 0.5 * a
        fn = mul(fn, 1.0 / a)
        for i in t:
            assert abs(length(norms[i]) - 1.0) < 1e-6, ("normal not unit", where)
            d = dot(fn, norms[i])
            worst = min(worst, d)
            assert d > (SMOOTH_MIN_DOT if smooth else 0.9999), ("winding disagrees with NORMAL", where, fn, norms[i])
        check_facing(rule, fn, [verts[i] for i in t], where)
    return area, worst


def check_closed_manifold(name, tris):
    """Every directed edge once, and its reverse once: closed, consistently oriented."""
    directed = {}
    for t in tris:
        for e in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0])):
            assert e not in directed, ("edge used twice in the same direction", name, e)
            directed[e] = True
    for (a, b) in directed:
        assert (b, a) in directed, ("open edge", name, (a, b))
    nv = len({i for t in tris for i in t})
    euler = nv - len(directed) // 2 + len(tris)
    assert euler == 2, ("not a sphere", name, euler)


def dist_point_segment_2d(p, a, b):
    ab = (b[0] - a[0], b[1] - a[1])
    t = max(0.0, min(1.0, ((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / (ab[0] ** 2 + ab[1] ** 2)))
    q = (a[0] + t * ab[0], a[1] + t * ab[1])
    return math.hypot(p[0] - q[0], p[1] - q[1])


def check_sphere(name, P, Nn, T, centre, radius, on_floor, others):
    check_closed_manifold(name, T)
    c = f32v(centre)
    for p, n in zip(P, Nn):
        r = length(sub(p, c))
        assert abs(r - radius) < 1e-6, ("vertex off the sphere", name, p, r)
        assert dot(normalize(sub(p, c)), n) > 1 - 1e-6, ("normal not radial", name, p, n)
    ymin = min(p[1] for p in P)
    if on_floor:
        assert ymin == FLOOR_Y, ("the sphere must touch the floor in its bottom vertex", ymin)
        assert sum(1 for p in P if p[1] == FLOOR_Y) == 1
    else:
        assert ymin > FLOOR_Y + 0.05, ("a floating sphere must clear the floor", ymin)
    # Clear of the walls and the ceiling.
    for k in (0, 2):
        assert -1.0 < c[k] - radius and c[k] + radius < 1.0
    assert c[1] + radius < 1.0
    # Clear of the tall box: distance from the centre to the box's footprint (a convex quad seen
    # from above; the box is taller than the sphere).
    tall = others["large-box"][0]
    foot = [(p[0], p[2]) for p in tall[:4]]
    d = min(dist_point_segment_2d((c[0], c[2]), foot[i - 1], foot[i]) for i in range(4))
    assert d > radius + 0.05, ("the sphere touches the tall box", d)
    return d


def check_kept_as_cornell(meshes):
    """Every shape kept from the unit box holds exactly the geometry of assets/cornell/cornell.gltf;
    white/green/red/light materials are identical; so is the camera."""
    gr, ref = read_meshes(os.path.join(CORNELL_DIR, "cornell.gltf"))
    n = 0
    for name, (P, N, T, M) in meshes.items():
        if name not in ref:
            continue
        P0, N0, T0, M0 = ref[name]
        assert (P0, N0, T0) == (P, N, T), name
        if M["name"] in ("white", "green", "red", "light"):
            for key in ("pbrMetallicRoughness", "emissiveFactor", "extensions", "doubleSided"):
                assert M0.get(key) == M.get(key), (name, key)
        n += 1
    return gr, n


def verify(path, name, shapes):
    g, meshes = read_meshes(path)
    assert list(meshes) == [s["name"] for s in shapes]
    gr, nkept = check_kept_as_cornell(meshes)
    assert gr["cameras"][0]["perspective"] == g["cameras"][0]["perspective"]
    cam = lambda x: [n for n in x["nodes"] if "camera" in n][0]  # noqa: E731
    assert cam(gr)["translation"] == cam(g)["translation"] and cam(gr)["rotation"] == cam(g)["rotation"]
    info = {"triangles": 0, "shapes": {}, "kept_from_cornell": nkept}
    for s in shapes:
        P, Nn, T, mat = meshes[s["name"]]
        assert P == [f32v(v) for v in s["vertices"]], s["name"]
        assert T == [tuple(t) for t in s["triangles"]], s["name"]
        area, worst = check_triangles(s["name"], P, Nn, T, s["facing"], s["smooth"])
        rec = {"triangles": len(T), "vertices": len(P), "area": area, "material": mat["name"]}
        if "sphere" in s:
            rec["clearance_to_tall_box"] = check_sphere(s["name"], P, Nn, T, *s["sphere"], meshes)
            rec["centre"], rec["radius"], rec["on_floor"] = s["sphere"]
            rec["worst_normal_dot"] = worst
            # Area of the inscribed polyhedron vs the sphere's 4 pi r^2.
            rec["area_ratio"] = area / (4 * math.pi * s["sphere"][1] ** 2)
        info["shapes"][s["name"]] = rec
        info["triangles"] += len(T)
    # Materials.
    mats = {m["name"]: m for m in g["materials"]}
    for m in g["materials"]:
        assert m["doubleSided"] is False
    if "mirror" in mats:
        pb = mats["mirror"]["pbrMetallicRoughness"]
        assert pb == {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 1.0, "roughnessFactor": 0.0}
        assert "extensions" not in mats["mirror"]
    if "glass" in mats:
        m = mats["glass"]
        assert m["pbrMetallicRoughness"] == {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0,
                                             "roughnessFactor": 0.0}
        assert m["extensions"] == {"KHR_materials_transmission": {"transmissionFactor": 1.0},
                                   "KHR_materials_ior": {"ior": 1.5},
                                   "KHR_materials_volume": {"thicknessFactor": 0.6}}
    # Every Lambertian material: metallic 0, roughness 1, its albedo, and no specular layer
    # (KHR_materials_specular specularFactor 0), plus the emission for emitters; nothing else.
    for m in g["materials"]:
        if m["name"] not in LAMBERTIAN:
            assert "KHR_materials_specular" not in m.get("extensions", {}), m["name"]
            continue
        rgb, L = LAMBERTIAN[m["name"]]
        assert m["pbrMetallicRoughness"] == {"baseColorFactor": [rgb[0], rgb[1], rgb[2], 1.0],
                                             "metallicFactor": 0.0, "roughnessFactor": 1.0}, m["name"]
        ext = dict(NO_SPECULAR_LAYER)
        if L is not None:
            ext["KHR_materials_emissive_strength"] = {"emissiveStrength": max(L)}
            radiance = [f * max(L) for f in m["emissiveFactor"]]
            assert all(abs(a - b) <= 1e-12 * b for a, b in zip(radiance, L)), (m["name"], radiance, L)
        else:
            assert "emissiveFactor" not in m, m["name"]
        assert m["extensions"] == ext, (m["name"], m["extensions"])
    used = {e for m in g["materials"] for e in m.get("extensions", {})}
    assert set(g["extensionsUsed"]) == used and "extensionsRequired" not in g
    assert ([m["name"] for m in g["materials"]], g["extensionsUsed"]) == EXPECTED_MATERIALS[name], (
        name, [m["name"] for m in g["materials"]], g["extensionsUsed"])
    info["materials"] = [m["name"] for m in g["materials"]]
    info["extensionsUsed"] = g["extensionsUsed"]
    if name == "kajiya":
        info["kajiya"] = verify_kajiya(g, meshes, info)
    return info


def verify_kajiya(g, meshes, info):
    """The small light emits the power of cornell's (a quarter of the area at 4x the radiance),
    from the same centre, facing down; the sphere floats clear of the floor."""
    _, ref = read_meshes(os.path.join(CORNELL_DIR, "cornell.gltf"))
    P0, N0, T0, M0 = ref[MC.LIGHT_SHAPE]
    P, N, T, M = meshes["small-light"]
    area0 = check_triangles("light", P0, N0, T0, ("dir", (0.0, -1.0, 0.0)), False)[0]
    area = info["shapes"]["small-light"]["area"]
    assert abs(area / area0 - 0.25) < 1e-6, (area, area0)
    assert abs(sum(centroid(P)[k] - centroid(P0)[k] for k in range(3))) < 1e-6 and all(p[1] == P0[0][1] for p in P)
    L0 = M0["extras"]["radiance_rgb"]
    L = [f * M["extensions"]["KHR_materials_emissive_strength"]["emissiveStrength"] for f in M["emissiveFactor"]]
    power = [math.pi * area * c for c in L]
    power0 = [math.pi * area0 * c for c in L0]
    assert all(abs(a / b - 1) < 1e-6 for a, b in zip(power, power0)), (power, power0)
    sp = meshes["glass-sphere"][0]
    return ("light %.4f x %.4f (area %.6f = cornell's / 4), radiance %s, power pi A L = %s (cornell's); "
            "sphere %.3f above the floor" % (
                max(p[0] for p in P) - min(p[0] for p in P), max(p[2] for p in P) - min(p[2] for p in P), area,
                [round(c, 6) for c in L], [round(c, 5) for c in power], min(p[1] for p in sp) - FLOOR_Y))


# ---------------------------------------------------------------------------
# manifest.json
# ---------------------------------------------------------------------------

RES = (64, 64)


def ashlight_args(depth):
    return ["--res", "%dx%d" % RES, "--max-depth", str(depth), "--rr-depth", "5"]


def mitsuba_args(depth, spp, seed):
    return ["--res", "%dx%d" % RES, "--max-depth", str(depth), "--rr-depth", "5", "--moments", "--no-png",
            "--spp", str(spp), "--seed", str(seed)]


SPECULAR_STRESSES = (
    "delta BSDFs: no light sampling at specular vertices, the light is reached through them only by "
    "BSDF-sampled paths (and, with MIS, such hits must get weight 1); ")
# name: (file, max_depth, seed, spp, stresses, expected)
MANIFEST = {
    "cornell_mirror_glass": ("cornell_mirror_glass", 8, 20000, 16384,
        SPECULAR_STRESSES + "the tall box a perfect mirror (F = 1) and a solid glass sphere (ior 1.5, exact "
        "Fresnel, total internal reflection, refraction in and out, a 3920-triangle sphere with smooth "
        "shading normals) in place of the short box; caustics from both on the floor and walls (found only "
        "by BSDF-sampled paths that hit the small light: noisy); the sphere seen in the mirror and the "
        "mirror through the sphere; ray offsets on specular chains",
        "equals its own reference (the caustic pixels are noisy: also compare 4x4 block means)"),
    "cornell_mirror": ("cornell_mirror", 8, 21000, 16384,
        SPECULAR_STRESSES + "the tall box a perfect mirror (F = 1 at every angle), the short box white "
        "Lambertian: the room seen in the mirror, the light's reflection, the mirror's caustic (light reflected "
        "onto the floor and the red wall)",
        "equals its own reference"),
    "cornell_glass": ("cornell_glass", 8, 22000, 16384,
        SPECULAR_STRESSES + "a solid glass sphere (ior 1.5, exact Fresnel, total internal reflection, smooth "
        "shading normals on 3920 triangles) in place of the short box, the tall box white Lambertian: refraction "
        "in and out, the floor caustic under the sphere (noisy)",
        "equals its own reference (the caustic pixels are noisy: also compare 4x4 block means)"),
    "cornell_mirror_glass_d2": ("cornell_mirror_glass", 2, 23000, 4096,
        "max_depth 2 (emission + direct light): the mirror and the sphere show only the light (its mirror "
        "image, its Fresnel reflection on the sphere), every other specular pixel is black; the depth "
        "count through delta vertices (Whitted-style depth limit)",
        "equals its own reference"),
    "cornell_mirror_glass_d3": ("cornell_mirror_glass", 3, 24000, 4096,
        "max_depth 3: the mirror shows the directly lit room; a path through the sphere (in, out) ends "
        "at the next hit, so the sphere shows only the light (and what one reflection shows); the depth "
        "count through delta vertices",
        "equals its own reference"),
    "cornell_mirror_glass_d4": ("cornell_mirror_glass", 4, 25000, 4096,
        "max_depth 4: the directly lit room seen through the sphere (in, out, direct light), one more "
        "bounce in the mirror; the depth count through delta vertices",
        "equals its own reference"),
    "kajiya": ("kajiya", 8, 26000, 65536,
        "Kajiya 1986 (The rendering equation): a caustic through glass and colour bleeding. The solid glass "
        "sphere of cornell_glass (ior 1.5) floats 0.15 above the floor and focuses a light of a quarter of "
        "cornell's area at 4x its radiance (the same power) into a small, sharp spot on the floor, inside the "
        "sphere's shadow, ~40x brighter than the shadow around it (light -> glass -> floor: found only by "
        "BSDF-sampled paths from the floor through the sphere to the small light; the direct integrator "
        "leaves it black); the tall box strongly saturated blue beside the white back wall and floor, and the "
        "red and green walls: colour bleeding by indirect diffuse light; diffuse -> glass -> light paths "
        "from every surface are rare and bright (fireflies), so the image mean needs many samples",
        "equals its own reference (image mean and the caustic pixels, see tests/specular_reference.rs)"),
}


def manifest():
    scenes = {}
    for name, (file, depth, seed, spp, stresses, expected) in MANIFEST.items():
        scenes[name] = {
            "file": file + ".gltf",
            "resolution": list(RES),
            "ashlight_args": ashlight_args(depth),
            "reference": "refs/%s.exr" % name,
            "reference_var": "refs/%s_var.exr" % name,
            "reference_meta": "refs/%s.json" % name,
            "mitsuba": {
                "script": "../shared/peers/mitsuba/render_ref.py",
                "integrator": "path", "variant": "llvm_ad_rgb", "spp": spp, "seed": seed,
                "passes": 16, "args": mitsuba_args(depth, spp, seed),
            },
            "stresses": stresses,
            "expected": expected,
            "compare_to": "self",
        }
    return {
        "about": "ashlight specular suite: the unit Cornell box with a perfect mirror (the tall box) and a solid "
                 "glass sphere (replacing the short box), each with a Mitsuba 3.9.1 reference (llvm_ad_rgb, path "
                 "integrator, box filter, rr_depth 5, 16 passes with seeds seed..seed+15, variance of the mean in "
                 "*_var.exr); the _d2/_d3/_d4 entries are cornell_mirror_glass at max_depth 2, 3, 4; kajiya is a "
                 "caustic through a floating glass sphere from a small light, and colour bleeding. Written by "
                 "make_scenes.py; references made by make_references.sh. File paths are relative to this "
                 "folder, mitsuba.script to the repository root; ashlight_args are to be given after "
                 "`ashlight render FILE` (add --spp).",
        "scenes": scenes,
    }


def main():
    outdir = sys.argv[1] if len(sys.argv) > 1 else HERE
    os.makedirs(outdir, exist_ok=True)
    print("%-22s %6s %9s  %s" % ("scene", "tris", "bytes", "materials / extensionsUsed"))
    spheres = {}
    for name, fn in SCENES.items():
        shapes = fn()
        path = os.path.join(outdir, name + ".gltf")
        with open(path, "w") as fh:
            json.dump(build_gltf(name, shapes), fh, separators=(",", ":"))
            fh.write("\n")
        r = verify(path, name, shapes)
        if "glass-sphere" in r["shapes"]:
            spheres.setdefault(tuple(r["shapes"]["glass-sphere"]["centre"]), (name, r["shapes"]["glass-sphere"]))
        print("%-22s %6d %9d  %s / %s" % (name, r["triangles"], os.path.getsize(path),
                                          ",".join(r["materials"]), ",".join(r["extensionsUsed"])))
        if "kajiya" in r:
            print("  kajiya: %s" % r["kajiya"])
    for name, sphere in spheres.values():
        print("glass-sphere (%s): %d triangles, %d vertices, centre %s, radius %g, %s, area %.4f%% of the true "
              "sphere's, worst face.vertex normal dot %.5f, %.3f clear of the tall box"
              % (name, sphere["triangles"], sphere["vertices"], list(sphere["centre"]), sphere["radius"],
                 "on the floor" if sphere["on_floor"] else "floating", 100 * sphere["area_ratio"],
                 sphere["worst_normal_dot"], sphere["clearance_to_tall_box"]))
    print("all windings, facings, the closed sphere, and the kept shapes == assets/cornell/cornell.gltf passed")
    mpath = os.path.join(outdir, "manifest.json")
    with open(mpath, "w") as fh:
        json.dump(manifest(), fh, indent=1)
        fh.write("\n")
    print("wrote %s" % mpath)


if __name__ == "__main__":
    main()
