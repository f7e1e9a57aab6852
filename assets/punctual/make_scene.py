"""Write cornell_punctual.gltf: the default Cornell box (../cornell/cornell.gltf, unchanged) with a
KHR_lights_punctual point light and a spot light added beside its area light.

The spot has innerConeAngle == outerConeAngle (a hard-edged cone): between the two angles glTF's
falloff (squared, linear in cos) and Mitsuba's (linear in angle) differ, so the reference is only
exact for a hard edge (the spec asks for inner < outer; ashlight takes inner == outer as the limit of
its falloff, a step, and Mitsuba's falloff has the same limit).

The spot hangs under the node "spot-rig", rotated and scaled by 3 (the scale must not change
anything), so the node-transform path is exercised against Mitsuba too.

    python3 assets/punctual/make_scene.py      # standard library only
"""

import json
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))


def quat_from_neg_z_to(d):
    """The unit quaternion (x, y, z, w) rotating (0, 0, -1) onto the unit vector d."""
    a = (0.0, 0.0, -1.0)
    cx, cy, cz = a[1] * d[2] - a[2] * d[1], a[2] * d[0] - a[0] * d[2], a[0] * d[1] - a[1] * d[0]
    w = 1.0 + sum(x * y for x, y in zip(a, d))
    n = math.sqrt(cx * cx + cy * cy + cz * cz + w * w)
    return [cx / n, cy / n, cz / n, w / n]


def main():
    with open(os.path.join(HERE, "..", "cornell", "cornell.gltf")) as f:
        doc = json.load(f)
    doc["extensionsUsed"] = sorted(set(doc.get("extensionsUsed", [])) | {"KHR_lights_punctual"})
    doc.setdefault("extensions", {})["KHR_lights_punctual"] = {
        "lights": [
            {"name": "point", "type": "point", "color": [1.0, 0.8, 0.6], "intensity": 0.6},
            {"name": "spot", "type": "spot", "color": [0.6, 0.8, 1.0], "intensity": 5.0,
             "spot": {"innerConeAngle": 0.6, "outerConeAngle": 0.6}},
        ]
    }
    d = (0.15, -1.0, 0.2)
    n = math.sqrt(sum(x * x for x in d))
    d = tuple(x / n for x in d)
    nodes = doc["nodes"]
    nodes.append({"name": "point-light", "translation": [0.45, 0.55, 0.35],
                  "extensions": {"KHR_lights_punctual": {"light": 0}}})
    # The rig is scaled by 3 and rotated; its child's translation is divided by 3 so the light sits
    # at (-0.3, 0.8, 0.55); the child's rotation is relative to the rig's.
    rig_q = [0.0, math.sin(math.radians(15)), 0.0, math.cos(math.radians(15))]  # 30 deg about +Y
    inv_q = [-rig_q[0], -rig_q[1], -rig_q[2], rig_q[3]]

    def rotate(q, v):
        x, y, z, w = q
        # v' = v + 2 w (q_v x v) + 2 q_v x (q_v x v)
        tx, ty, tz = 2 * (y * v[2] - z * v[1]), 2 * (z * v[0] - x * v[2]), 2 * (x * v[1] - y * v[0])
        return (v[0] + w * tx + (y * tz - z * ty), v[1] + w * ty + (z * tx - x * tz), v[2] + w * tz + (x * ty - y * tx))

    local_pos = rotate(inv_q, (-0.3 / 3, 0.8 / 3, 0.55 / 3))
    local_dir = rotate(inv_q, d)
    rig = len(nodes)
    nodes.append({"name": "spot-rig", "rotation": rig_q, "scale": [3.0, 3.0, 3.0], "children": [rig + 1]})
    nodes.append({"name": "spot-light", "translation": list(local_pos), "rotation": quat_from_neg_z_to(local_dir),
                  "extensions": {"KHR_lights_punctual": {"light": 1}}})
    doc["scenes"][0]["nodes"] += [rig - 1, rig]
    out = os.path.join(HERE, "cornell_punctual.gltf")
    with open(out, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    print("wrote", out, "spot direction", d)
    manifest = {
        "about": "ashlight punctual-light scene: the default Cornell box with a point and a spot light added "
                 "(KHR_lights_punctual), with its Mitsuba 3.9.1 reference (make_reference.sh: llvm_ad_rgb, path, "
                 "box filter, max_depth 8, rr_depth 5, 16 passes, variance of the mean in *_var.exr). Written by "
                 "make_scene.py; same format as ../specular/manifest.json.",
        "scenes": {
            "cornell_punctual": {
                "file": "cornell_punctual.gltf",
                "resolution": [64, 64],
                "ashlight_args": ["--res", "64x64", "--max-depth", "8", "--rr-depth", "5"],
                "reference": "refs/cornell_punctual_64.exr",
                "reference_var": "refs/cornell_punctual_64_var.exr",
                "reference_meta": "refs/cornell_punctual_64.json",
                "compare_to": "self",
            }
        },
    }
    with open(os.path.join(HERE, "manifest.json"), "w") as f:
        json.dump(manifest, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main()
