#!/usr/bin/env bash
# Regenerate the specular scenes and their Mitsuba 3 references (assets/specular/refs/).
#
#   bash assets/specular/make_references.sh                      # everything (~5 min on 2 cores)
#   bash assets/specular/make_references.sh cornell_mirror_glass_d2 cornell_glass   # some entries
#   bash assets/specular/make_references.sh --check [ENTRY...]   # scenes + conversion checks only
#
# Needs the Mitsuba peer (../shared/peers/mitsuba, set up by its setup.sh). $MITSUBA_PEER and
# $MITSUBA_VENV override where it and its venv are. The commands below are the exact ones that
# made the committed references; the options are also in manifest.json, and summarize_refs.py
# checks that each refs/<entry>.json matches the manifest.
set -euo pipefail
CHECK_ONLY=""
if [ "${1:-}" = "--check" ]; then CHECK_ONLY=1; shift; fi  # conversion checks only, no render
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
P="${MITSUBA_PEER:-$HERE/../../../shared/peers/mitsuba}"
VENV="${MITSUBA_VENV:-$HOME/.cache/mitsuba-peer/venv}"
cd "$HERE"
. "$VENV/bin/activate"

python3 make_scenes.py

# Every scene must convert with exactly the expected mapping: glass -> dielectric (ior 1.5 / 1),
# mirror -> conductor (none x 1), every Lambertian material -> diffuse with its baseColor, and no
# approximate mapping ("differs", the lines --strict lists) or warning other than the ones README.md
# explains (exact Fresnel for the glass, which ashlight implements too; KHR_materials_volume is only
# the solid/thin switch here, with no attenuation; the conductor's constant F = 1 equals glTF's
# Schlick F with F0 = 1 exactly; KHR_materials_specular is specularFactor 0 on the Lambertian
# materials, i.e. no specular layer, which is what `diffuse` is). Material indices are replaced by N.
ALLOWED_APPROX="material N 'glass': KHR_materials_volume ignored; dielectric: exact Fresnel (glTF: Schlick); KHR_materials_volume attenuation ignored
material N 'mirror': metal: Fresnel = constant baseColor (glTF: Schlick, baseColor -> 1 at grazing)
material N 'white': KHR_materials_specular ignored
material N 'green': KHR_materials_specular ignored
material N 'red': KHR_materials_specular ignored
material N 'light': KHR_materials_specular ignored
material N 'blue': KHR_materials_specular ignored
material N 'small-light': KHR_materials_specular ignored"
ALLOWED_WARN="gltf2mitsuba: warning: KHR_materials_volume is not modelled and was ignored [material N 'glass']
gltf2mitsuba: warning: metal mapped to Mitsuba conductor (material 'none' x baseColor): Fresnel is the constant baseColor, not glTF's Schlick F0=baseColor -> 1 at grazing [material N 'mirror']
gltf2mitsuba: warning: KHR_materials_specular is not modelled and was ignored [material N 'white', material N 'green', material N 'red', material N 'light']
gltf2mitsuba: warning: KHR_materials_specular is not modelled and was ignored [material N 'white', material N 'green', material N 'red', material N 'blue', material N 'small-light']"
check() {  # scene.gltf
  local log strict bad
  log="$(python "$P/gltf2mitsuba.py" "$1" --res 64x64 2>&1)"
  strict="$(python "$P/gltf2mitsuba.py" "$1" --res 64x64 --strict --no-load 2>&1 || true)"
  bad="$( { grep -E '^  material [0-9]+ ' <<<"$strict" | sed -E 's/^  material [0-9]+ /material N /' \
              | grep -vxF "$ALLOWED_APPROX" || true
            grep -i 'warning' <<<"$log" | sed -E 's/(\[|, )material [0-9]+ /\1material N /g' \
              | grep -vxF "$ALLOWED_WARN" || true; } )"
  if [ -n "$bad" ]; then
    echo "$log"; echo "make_references: $1: unexpected mapping: $bad" >&2; exit 1
  fi
  # The BSDFs themselves, from the converter's scene dict: one dielectric (int_ior 1.5, ext_ior 1,
  # transmittance 1) in the glass scenes (cornell_*glass*, kajiya), one conductor (material none,
  # reflectance 1) in the mirror scenes, and nothing else but diffuse; each glTF material with
  # KHR_materials_specular (specularFactor 0: the Lambertian ones) is `diffuse` with reflectance =
  # its baseColor, and the one area emitter's radiance is its emissiveFactor x emissiveStrength.
  local js; js="$(mktemp --suffix=.json)"
  python "$P/gltf2mitsuba.py" "$1" --res 64x64 --no-load --json "$js" >/dev/null 2>&1
  python - "$js" "$1" <<'PYEOF' || { rm -f "$js"; echo "make_references: $1: unexpected BSDFs" >&2; exit 1; }
import json, sys
d, name = json.load(open(sys.argv[1])), sys.argv[2]
found = []
def walk(x):
    if isinstance(x, dict):
        if x.get("type") in ("diffuse", "conductor", "roughconductor", "dielectric", "thindielectric",
                             "roughdielectric", "twosided", "blendbsdf", "mask", "plastic"):
            found.append(x)
        for v in x.values():
            walk(v)
    elif isinstance(x, list):
        for v in x:
            walk(v)
walk(d)
one = {"type": "rgb", "value": [1.0, 1.0, 1.0]}
glass = [b for b in found if b["type"] == "dielectric"]
metal = [b for b in found if b["type"] == "conductor"]
assert all(b["type"] in ("diffuse", "dielectric", "conductor") for b in found), found
assert len(glass) == ("glass" in name or name == "kajiya.gltf"), glass
assert len(metal) == ("mirror" in name), metal
for b in glass:
    assert (b["int_ior"], b["ext_ior"], b["specular_transmittance"]) == (1.5, 1.0, one), b
for b in metal:
    assert (b["material"], b["specular_reflectance"]) == ("none", one), b
g = json.load(open(name))
lamb = [i for i, m in enumerate(g["materials"]) if "KHR_materials_specular" in m.get("extensions", {})]
assert lamb and all(g["materials"][i]["extensions"]["KHR_materials_specular"] == {"specularFactor": 0.0}
                    for i in lamb), lamb
for i in lamb:
    want = {"type": "diffuse", "reflectance": {"type": "rgb", "value": g["materials"][i]["pbrMetallicRoughness"]
                                                         ["baseColorFactor"][:3]}}
    assert d["mat-%d" % i] == want, (i, d["mat-%d" % i], want)
emitters = [(v["bsdf"]["id"], v["emitter"]) for v in d.values() if isinstance(v, dict) and "emitter" in v]
assert len(emitters) == 1, emitters
(mid, em), = emitters
m = g["materials"][int(mid[len("mat-"):])]
L = [f * m["extensions"]["KHR_materials_emissive_strength"]["emissiveStrength"] for f in m["emissiveFactor"]]
assert em["type"] == "area" and all(abs(a - b) <= 1e-12 * b for a, b in zip(em["radiance"]["value"], L)), (em, L)
print("  diffuse (specularFactor 0): %s; area emitter on %s, radiance %s" % (
    ", ".join("%d '%s'" % (i, g["materials"][i]["name"]) for i in lamb), m["name"], em["radiance"]["value"]))
print("  BSDFs: %s" % "; ".join(json.dumps(b, separators=(",", ":")) for b in glass + metal))
PYEOF
  rm -f "$js"
  grep -E "'(glass|mirror)': " <<<"$log" || true
  grep "loaded it" <<<"$log"
}

mkdir -p refs
SCENES="${*:-}"
want() { [ -z "$SCENES" ] || [[ " $SCENES " == *" $1 "* ]]; }
run() {  # entry scene max_depth seed spp; Mitsuba's standard `path` integrator
  local e=$1 s=$2 d=$3 seed=$4 spp=$5
  want "$e" || return 0
  check "$s.gltf"
  [ -z "$CHECK_ONLY" ] || return 0
  python "$P/render_ref.py" "$s.gltf" --res 64x64 --max-depth "$d" --rr-depth 5 --moments --no-png \
    --spp "$spp" --seed "$seed" --out "refs/$e.exr" 2>&1 | grep -E '^rendered' || true
}

run cornell_mirror_glass    cornell_mirror_glass 8 20000 16384
run cornell_mirror          cornell_mirror       8 21000 16384
run cornell_glass           cornell_glass        8 22000 16384
run cornell_mirror_glass_d2 cornell_mirror_glass 2 23000 4096
run cornell_mirror_glass_d3 cornell_mirror_glass 3 24000 4096
run cornell_mirror_glass_d4 cornell_mirror_glass 4 25000 4096
run kajiya                  kajiya               8 26000 65536

[ -z "$CHECK_ONLY" ] || { echo "make_references: conversion checks passed (--check: nothing rendered)"; exit 0; }
rm -f refs/*.png
python summarize_refs.py
