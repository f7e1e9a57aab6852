#!/usr/bin/env python3
"""Write a large glTF scene by instancing a model many times: the scale benchmark of the README.

    python3 assets/scale/make_instanced.py MODEL.glb OUT_DIR --count N
    python3 assets/scale/make_instanced.py MODEL.glb OUT_DIR --interior
    python3 assets/scale/make_instanced.py MODEL.glb OUT_DIR --box [--lambertian]

OUT_DIR/instanced.gltf places N copies of the model's meshes on a square grid over a floor (every copy
its own node, so the renderer flattens N x the model's triangles), lit by a quad area light above the
grid, with a camera looking down at it. With --interior the model is taken as a room (one copy, no
floor): the light hangs just below the ceiling at the centre of the bounds and the camera stands
inside (the README's ConferenceRoom scene). With --box one copy stands on the floor of a closed room
(white walls, a red one on -x and a green one on +x, the wall behind the camera closed too) lit by a
quad light under the ceiling, the camera inside looking at it: "the bunny in a box", an interior whose
paths all stay inside. --lambertian gives the model's materials specularFactor 0, so that ashlight
and the Mitsuba peer (which drops glTF's default dielectric specular layer) render the same
materials; the light is always a black Lambertian emitter. The model's binary chunk is written
beside it as model.bin and referenced, not copied into the glTF: nothing of the model is committed to
the repository (the README uses the shared Stanford bunny, 144,046 triangles: --count 36 gives
5.19 M triangles).
Standard library only.
"""
import argparse
import json
import math
import os
import struct


def read_glb(path):
    data = open(path, "rb").read()
    magic, _version, _length = struct.unpack_from("<III", data, 0)
    if magic != 0x46546C67:
        raise SystemExit(f"{path}: not a GLB file")
    json_len, _ = struct.unpack_from("<II", data, 12)
    doc = json.loads(data[20:20 + json_len])
    off = 20 + json_len
    bin_len, _ = struct.unpack_from("<II", data, off)
    return doc, data[off + 8:off + 8 + bin_len]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("model")
    ap.add_argument("out_dir")
    ap.add_argument("--count", type=int, default=36)
    ap.add_argument("--interior", action="store_true")
    ap.add_argument("--box", action="store_true")
    ap.add_argument("--lambertian", action="store_true",
                    help="give the model's materials KHR_materials_specular specularFactor 0, as the Cornell "
                         "box has: the Mitsuba peer drops glTF's default dielectric specular layer of a rough "
                         "non-metal (its convention), so only then do both renderers see the same material")
    a = ap.parse_args()
    if a.interior and a.box:
        raise SystemExit("--interior and --box exclude each other")
    if a.interior or a.box:
        a.count = 1
    doc, blob = read_glb(a.model)
    os.makedirs(a.out_dir, exist_ok=True)
    # Bounds of the model from its POSITION accessors' min/max.
    lo, hi = [math.inf] * 3, [-math.inf] * 3
    for m in doc["meshes"]:
        for p in m["primitives"]:
            acc = doc["accessors"][p["attributes"]["POSITION"]]
            lo = [min(x, y) for x, y in zip(lo, acc["min"])]
            hi = [max(x, y) for x, y in zip(hi, acc["max"])]
    size = max(h - l for h, l in zip(hi, lo))
    side = math.ceil(math.sqrt(a.count))
    spacing = 1.2 * size
    extent = side * spacing

    # Floor and light: appended as an extra buffer of positions and indices.
    half = 0.6 * extent
    ly = (hi[1] - lo[1]) * 3.0 + lo[1]
    lh = 0.15 * extent
    if a.interior:
        ly = hi[1] - 0.02 * (hi[1] - lo[1])
        lh = 0.05 * size
        half = 0.5 * size  # (the floor is not placed in a room)
    if a.box:
        # A room of half-width 1.5 * size around the model (centred on it at the origin, as the copy
        # below is), 2 * size high from the model's foot, the light 1 % of the height under the ceiling.
        half = 1.5 * size
        top = lo[1] + 2.0 * size
        ly = top - 0.01 * (top - lo[1])
        lh = 0.2 * size
    floor = [(-half, lo[1], -half), (half, lo[1], -half), (half, lo[1], half), (-half, lo[1], half)]
    light = [(-lh, ly, -lh), (-lh, ly, lh), (lh, ly, lh), (lh, ly, -lh)]  # faces -y
    quads = [floor, light]  # each wound (0, 2, 1), (0, 3, 2): floor faces +y, light -y
    if a.box:
        y0, y1 = lo[1], top
        # Ceiling, back (-z), front (+z, behind the camera), left (-x, red), right (+x, green): corners
        # ordered so that the same winding faces the room's inside.
        quads += [
            [(-half, y1, -half), (-half, y1, half), (half, y1, half), (half, y1, -half)],
            [(-half, y0, -half), (-half, y1, -half), (half, y1, -half), (half, y0, -half)],
            [(-half, y0, half), (half, y0, half), (half, y1, half), (-half, y1, half)],
            [(-half, y0, -half), (-half, y0, half), (-half, y1, half), (-half, y1, -half)],
            [(half, y0, -half), (half, y1, -half), (half, y1, half), (half, y0, half)],
        ]
    extra = b"".join(struct.pack("<3f", *v) for q in quads for v in q)
    idx = b"".join(struct.pack("<6H", 0, 2, 1, 0, 3, 2) for _ in quads)
    pad = (-len(blob)) % 4
    base = len(blob) + pad
    blob2 = blob + b"\0" * pad + extra + idx
    views = doc["bufferViews"]
    accs = doc["accessors"]
    v_pos = len(views)
    views.append({"buffer": 0, "byteOffset": base, "byteLength": len(extra)})
    views.append({"buffer": 0, "byteOffset": base + len(extra), "byteLength": len(idx)})
    acc0 = len(accs)  # quad k's positions are accessor acc0 + 2k, its indices acc0 + 2k + 1
    for k, verts in enumerate(quads):
        accs.append({"bufferView": v_pos, "byteOffset": 48 * k, "componentType": 5126, "count": 4, "type": "VEC3",
                     "min": [min(v[i] for v in verts) for i in range(3)],
                     "max": [max(v[i] for v in verts) for i in range(3)]})
        accs.append({"bufferView": v_pos + 1, "byteOffset": 12 * k, "componentType": 5123, "count": 6,
                     "type": "SCALAR"})
    mats = doc.setdefault("materials", [])
    if a.lambertian:
        for m in mats:
            m.setdefault("extensions", {})["KHR_materials_specular"] = {"specularFactor": 0}
    m_floor = len(mats)
    mats.append({"name": "floor", "pbrMetallicRoughness": {"baseColorFactor": [0.6, 0.6, 0.6, 1], "metallicFactor": 0},
                 "extensions": {"KHR_materials_specular": {"specularFactor": 0}}})
    # The light is a black Lambertian emitter (no glTF default specular layer, which the Mitsuba peer
    # drops and which would compile the coat into the kernel of an otherwise Lambertian scene).
    mats.append({"name": "light", "emissiveFactor": [1, 1, 1],
                 "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 20.0},
                                "KHR_materials_specular": {"specularFactor": 0}},
                 "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0}})
    for name, rgb in (("red wall", [0.6, 0.1, 0.1]), ("green wall", [0.1, 0.6, 0.1])) if a.box else ():
        mats.append({"name": name, "pbrMetallicRoughness": {"baseColorFactor": rgb + [1], "metallicFactor": 0},
                     "extensions": {"KHR_materials_specular": {"specularFactor": 0}}})
    def prim(k, material):
        return {"attributes": {"POSITION": acc0 + 2 * k}, "indices": acc0 + 2 * k + 1, "material": material}

    meshes = doc["meshes"]
    model_meshes = list(range(len(meshes)))
    mesh_floor = len(meshes)
    meshes.append({"name": "floor", "primitives": [prim(0, m_floor)]})
    meshes.append({"name": "light", "primitives": [prim(1, m_floor + 1)]})
    if a.box:
        wall_mats = [m_floor, m_floor, m_floor, m_floor + 2, m_floor + 3]  # ceiling, back, front, left, right
        meshes.append({"name": "walls", "primitives": [prim(2 + k, wall_mats[k]) for k in range(len(quads) - 2)]})
    nodes = []
    cx, cz = (lo[0] + hi[0]) / 2, (lo[2] + hi[2]) / 2
    for i in range(a.count):
        gx, gz = i % side, i // side
        t = [(gx - (side - 1) / 2) * spacing - cx, 0.0, (gz - (side - 1) / 2) * spacing - cz]
        for m in model_meshes:
            nodes.append({"name": f"copy{i}", "mesh": m, "translation": t})
    if not a.interior:
        nodes.append({"name": "floor", "mesh": mesh_floor})
    nodes.append({"name": "light", "mesh": mesh_floor + 1})
    if a.box:
        nodes.append({"name": "walls", "mesh": mesh_floor + 2})
    # Camera above the grid's near edge, looking at its centre.
    eye = [0.0, ly * 0.9 + 0.3 * extent, 0.95 * extent]
    target = [0.0, lo[1], 0.0]
    if a.interior:
        # Inside the room: at 40 % of its height, 30 % of the way from the +z wall, looking at the centre.
        eye = [0.0, lo[1] + 0.4 * (hi[1] - lo[1]), 0.35 * (hi[2] - lo[2])]
        target = [0.0, lo[1] + 0.3 * (hi[1] - lo[1]), 0.0]
    if a.box:
        # Inside the room, 5 % of its width from the front wall, level with the model's middle.
        eye = [0.0, 0.5 * (lo[1] + hi[1]) + 0.1 * size, 0.95 * half]
        target = [0.0, 0.5 * (lo[1] + hi[1]), 0.0]
    f = [t - e for t, e in zip(target, eye)]
    n = math.sqrt(sum(x * x for x in f))
    f = [x / n for x in f]
    pitch = math.asin(-f[1])
    q = [-math.sin(pitch / 2), 0.0, 0.0, math.cos(pitch / 2)]  # rotation about +x looking down -z
    doc["cameras"] = [{"type": "perspective", "perspective": {"yfov": 0.9, "znear": 0.01}}]
    nodes.append({"name": "camera", "camera": 0, "translation": eye, "rotation": q})
    doc["nodes"] = nodes
    doc["scenes"] = [{"nodes": list(range(len(nodes)))}]
    doc["scene"] = 0
    doc["buffers"] = [{"uri": "model.bin", "byteLength": len(blob2)}]
    for k in ("extensionsUsed",):
        doc[k] = sorted(set(doc.get(k, [])) | {"KHR_materials_specular", "KHR_materials_emissive_strength"})
    doc.pop("extensionsRequired", None)
    open(os.path.join(a.out_dir, "model.bin"), "wb").write(blob2)
    json.dump(doc, open(os.path.join(a.out_dir, "instanced.gltf"), "w"), indent=1)
    tris = 0
    for m in model_meshes:
        for p in meshes[m]["primitives"]:
            tris += accs[p["indices"]]["count"] // 3 if "indices" in p else accs[p["attributes"]["POSITION"]]["count"] // 3
    print(f"{a.out_dir}/instanced.gltf: {a.count} copies x {tris} triangles = {a.count * tris} "
          f"(+ {2 * len(quads) - (2 if a.interior else 0)} floor, light and walls)")


if __name__ == "__main__":
    main()
