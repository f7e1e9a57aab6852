#!/usr/bin/env python3
"""The media test scenes and their Mitsuba 3 `volpath` references.

Writes assets/media/cornell_fog.gltf: the default Cornell box (assets/cornell/cornell.gltf, copied)
with a floating sphere of scattering medium: an icosphere (level 3, 1280 flat triangles, radius
RADIUS at CENTRE, clear of both boxes) whose material is an invisible, index-matched boundary
(KHR_materials_transmission 1, KHR_materials_ior 1, white) with extras.medium = MEDIUM
(Henyey-Greenstein g = 0.7); and assets/media/cornell_fog_glass.gltf, the same sphere as a smooth glass
container (ior 1.5) of the same medium.

With --render SPP it renders the reference with Mitsuba 3 (the peer's converter for the box, camera
and light; the sphere's BSDF replaced by `null` with a `homogeneous` interior of the same
coefficients: sigma_t = sigma_a + sigma_s, albedo = sigma_s / sigma_t, phase hg g; for the glass
container `dielectric` int_ior 1.5, ext_ior 1 with that interior) with `volpath`,
max_depth MAX_DEPTH, rr_depth 5, box filter, in 16 passes, and writes refs/NAME.exr (half
floats) and refs/NAME_var.exr (the variance of the mean, from the passes) and a JSON record.
MAX_DEPTH is large so that the depth conventions (ashlight crosses index-matched boundaries without
a vertex) do not matter: the light left after 100 vertices is below 1e-5 of the image.

Usage (repository root):
    python3 assets/media/make_media_refs.py                    # the scene only (standard library)
    . ~/.cache/mitsuba-peer/venv/bin/activate
    python3 assets/media/make_media_refs.py --render 4096      # + the references (as committed; ~4 min)
"""

import argparse
import base64
import json
import math
import os
import struct
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..", "..")
PEER = os.environ.get("MITSUBA_PEER", os.path.join(ROOT, "..", "shared", "peers", "mitsuba"))

CENTRE = (0.35, 0.45, 0.3)
RADIUS = 0.35
MEDIUM = {"sigma_a": [0.3, 0.6, 1.0], "sigma_s": [3.0, 3.0, 3.0], "phase": {"type": "hg", "g": 0.7}}
RES = 64
MAX_DEPTH = 100


def icosphere(levels):
    t = (1 + 5 ** 0.5) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
         (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    norm = lambda p: tuple(c / math.sqrt(sum(x * x for x in p)) for c in p)  # noqa: E731
    v = [norm(p) for p in v]
    faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2),
             (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11),
             (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    tris = [tuple(v[i] for i in f) for f in faces]
    for _ in range(levels):
        nxt = []
        for a, b, c in tris:
            ab, bc, ca = (norm(tuple((x + y) / 2 for x, y in zip(p, q))) for p, q in ((a, b), (b, c), (c, a)))
            nxt += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        tris = nxt
    return tris  # counter-clockwise seen from outside


# cornell_fog_point: the fog box with a point light (KHR_lights_punctual) beside the sphere as well.
POINT_LIGHT = {"name": "point", "type": "point", "color": [1.0, 0.9, 0.8], "intensity": 0.4}
POINT_AT = [-0.3, 0.55, 0.25]


def make_scene(name, ior, point=False):
    g = json.load(open(os.path.join(ROOT, "assets", "cornell", "cornell.gltf")))
    # Clear of the boxes: the sphere's distance to each box's bounds exceeds its radius.
    for mesh_name in ("small-box", "large-box"):
        (node,) = [n for n in g["nodes"] if n.get("name") == mesh_name]
        prim = g["meshes"][node["mesh"]]["primitives"][0]
        acc = g["accessors"][prim["attributes"]["POSITION"]]
        d2 = sum(max(lo - c, 0, c - hi) ** 2 for lo, hi, c in zip(acc["min"], acc["max"], CENTRE))
        assert math.sqrt(d2) > RADIUS + 0.02, (mesh_name, math.sqrt(d2))
    assert all(abs(c) + RADIUS < 0.98 for c in CENTRE)
    tris = icosphere(3)
    data = b"".join(struct.pack("<3f", *(c + RADIUS * x for c, x in zip(CENTRE, p))) for t in tris for p in t)
    pts = [[c + RADIUS * x for c, x in zip(CENTRE, p)] for t in tris for p in t]
    g["buffers"].append({"byteLength": len(data),
                         "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode()})
    g["bufferViews"].append({"buffer": len(g["buffers"]) - 1, "byteOffset": 0, "byteLength": len(data),
                             "target": 34962})
    g["accessors"].append({"bufferView": len(g["bufferViews"]) - 1, "componentType": 5126, "count": len(pts),
                           "type": "VEC3", "min": [min(p[k] for p in pts) for k in range(3)],
                           "max": [max(p[k] for p in pts) for k in range(3)]})
    g["materials"].append({
        "name": "fog", "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0.0,
                                                "roughnessFactor": 0.0},
        "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0},
                       "KHR_materials_ior": {"ior": ior}},
        "extras": {"medium": MEDIUM}})
    g["meshes"].append({"name": "fog-sphere", "primitives": [{"attributes": {"POSITION": len(g["accessors"]) - 1},
                                                              "material": len(g["materials"]) - 1}]})
    g["nodes"].append({"name": "fog-sphere", "mesh": len(g["meshes"]) - 1})
    g["scenes"][0]["nodes"].append(len(g["nodes"]) - 1)
    g["extensionsUsed"] = sorted(set(g["extensionsUsed"]) | {"KHR_materials_transmission", "KHR_materials_ior"})
    if point:
        g["extensionsUsed"] = sorted(set(g["extensionsUsed"]) | {"KHR_lights_punctual"})
        g.setdefault("extensions", {})["KHR_lights_punctual"] = {"lights": [POINT_LIGHT]}
        g["nodes"].append({"name": "point-light", "translation": POINT_AT,
                           "extensions": {"KHR_lights_punctual": {"light": 0}}})
        g["scenes"][0]["nodes"].append(len(g["nodes"]) - 1)
    out = os.path.join(HERE, name + ".gltf")
    with open(out, "w") as f:
        json.dump(g, f, indent=1)
    print(f"wrote {out}: sphere of {len(tris)} triangles, radius {RADIUS} at {CENTRE}, medium {MEDIUM}")
    return out


def render(name, scene_path, spp, ior):
    sys.path.insert(0, PEER)
    import gltf2mitsuba as g2m  # noqa: E402
    g2m.ensure_llvm_env("llvm_ad_rgb")
    import numpy as np
    import mitsuba as mi
    mi.set_variant("llvm_ad_rgb")
    opts = argparse.Namespace(res=f"{RES}x{RES}", spp=spp, seed=0, max_depth=MAX_DEPTH, rr_depth=5,
                              hide_emitters=False, camera=None, lookat=None, fov=None)
    ap = argparse.ArgumentParser()
    g2m.add_converter_args(ap)
    opts = ap.parse_args(["--res", f"{RES}x{RES}", "--max-depth", str(MAX_DEPTH), "--rr-depth", "5"])
    conv = g2m.convert(scene_path, opts)
    d = conv.mitsuba_dict()
    fog_mat = len(json.load(open(scene_path))["materials"]) - 1
    fog = [k for k, v in d.items() if isinstance(v, dict) and v.get("type") == "ply"
           and isinstance(v.get("bsdf"), dict) and v["bsdf"].get("id") == f"mat-{fog_mat}"]
    assert len(fog) == 1, fog
    sa, ss = MEDIUM["sigma_a"], MEDIUM["sigma_s"]
    st = [a + s for a, s in zip(sa, ss)]
    d[fog[0]]["bsdf"] = {"type": "null"} if ior == 1.0 else {"type": "dielectric", "int_ior": ior, "ext_ior": 1.0}
    # (An RGB value must lie in [0, 1]: sigma_t = scale * rgb.)
    d[fog[0]]["interior"] = {"type": "homogeneous", "scale": max(st),
                             "sigma_t": {"type": "rgb", "value": [t / max(st) for t in st]},
                             "albedo": {"type": "rgb", "value": [s / t for s, t in zip(ss, st)]},
                             "phase": {"type": "hg", "g": MEDIUM["phase"]["g"]}}
    d["integrator"] = {"type": "volpath", "max_depth": MAX_DEPTH, "rr_depth": 5}
    scene = mi.load_dict(d)
    passes = 16
    acc = np.zeros((RES, RES, 3))
    acc2 = np.zeros((RES, RES, 3))
    t0 = time.perf_counter()
    for i in range(passes):
        m = np.asarray(mi.render(scene, spp=spp // passes, seed=1000 + i), dtype=np.float64)[..., :3]
        acc += m
        acc2 += m * m
    secs = time.perf_counter() - t0
    mean = acc / passes
    var = np.maximum(acc2 / passes - mean * mean, 0) * passes / (passes - 1) / passes
    os.makedirs(os.path.join(HERE, "refs"), exist_ok=True)
    for file, img in ((name + ".exr", mean), (name + "_var.exr", var)):
        bmp = mi.Bitmap(img.astype(np.float16), mi.Bitmap.PixelFormat.RGB)
        bmp.write(os.path.join(HERE, "refs", file))
    rec = {"scene": name + ".gltf", "boundary": d[fog[0]]["bsdf"], "res": RES, "spp": spp, "passes": passes, "integrator": "volpath",
           "max_depth": MAX_DEPTH, "rr_depth": 5, "variant": "llvm_ad_rgb", "mitsuba": mi.__version__,
           "render_s": round(secs, 2), "mean_rgb": [float(x) for x in mean.reshape(-1, 3).mean(0)],
           "medium": MEDIUM, "note": "times on the shared 2-core machine, busy"}
    json.dump(rec, open(os.path.join(HERE, "refs", name + ".json"), "w"), indent=1)
    print(json.dumps(rec))
    conv.cleanup()


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--render", type=int, default=0, metavar="SPP")
    ap.add_argument("--only", default=None, help="cornell_fog, cornell_fog_glass or cornell_fog_point")
    a = ap.parse_args()
    for name, ior, point in (("cornell_fog", 1.0, False), ("cornell_fog_glass", 1.5, False),
                             ("cornell_fog_point", 1.0, True)):
        if a.only not in (None, name):
            continue
        path = make_scene(name, ior, point)
        if a.render:
            render(name, path, a.render, ior)
