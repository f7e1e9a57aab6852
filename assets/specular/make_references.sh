#!/usr/bin/env bash
# Regenerate the specular scenes and their Mitsuba 3 references (assets/specular/refs/).
#
#   bash assets/specular/make_references.sh                      # everything (~2 min on 2 cores)
#   bash assets/specular/make_references.sh cornell_mirror_glass_d2 cornell_glass   # some entries
#
# Needs the Mitsuba peer (../shared/peers/mitsuba, set up by its setup.sh). $MITSUBA_PEER and
# $MITSUBA_VENV override where it and its venv are. The commands below are the exact ones that
# made the committed references; the options are also in manifest.json, and summarize_refs.py
# checks that each refs/<entry>.json matches the manifest.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
P="${MITSUBA_PEER:-$HERE/../../../shared/peers/mitsuba}"
VENV="${MITSUBA_VENV:-$HOME/.cache/mitsuba-peer/venv}"
cd "$HERE"
. "$VENV/bin/activate"

python3 make_scenes.py

# Every scene must convert with exactly the expected mapping: glass -> dielectric (ior 1.5 / 1),
# mirror -> conductor (none x 1), and no approximate mapping ("differs", the lines --strict lists)
# or warning other than the ones README.md explains (exact Fresnel for the glass, which ashlight
# implements too; KHR_materials_volume is only the solid/thin switch here, with no attenuation; the
# conductor's constant F = 1 equals glTF's Schlick F with F0 = 1 exactly).
ALLOWED_APPROX="material N 'glass': KHR_materials_volume ignored; dielectric: exact Fresnel (glTF: Schlick); KHR_materials_volume attenuation ignored
material N 'mirror': metal: Fresnel = constant baseColor (glTF: Schlick, baseColor -> 1 at grazing)"
ALLOWED_WARN="gltf2mitsuba: warning: KHR_materials_volume is not modelled and was ignored [material N 'glass']
gltf2mitsuba: warning: metal mapped to Mitsuba conductor (material 'none' x baseColor): Fresnel is the constant baseColor, not glTF's Schlick F0=baseColor -> 1 at grazing [material N 'mirror']"
check() {  # scene.gltf
  local log strict bad
  log="$(python "$P/gltf2mitsuba.py" "$1" --res 64x64 2>&1)"
  strict="$(python "$P/gltf2mitsuba.py" "$1" --res 64x64 --strict --no-load 2>&1 || true)"
  bad="$( { grep -E '^  material [0-9]+ ' <<<"$strict" | sed -E 's/^  material [0-9]+ /material N /' \
              | grep -vxF "$ALLOWED_APPROX" || true
            grep -i 'warning' <<<"$log" | sed -E 's/\[material [0-9]+ /[material N /' \
              | grep -vxF "$ALLOWED_WARN" || true; } )"
  if [ -n "$bad" ]; then
    echo "$log"; echo "make_references: $1: unexpected mapping: $bad" >&2; exit 1
  fi
  # The BSDFs themselves, from the converter's scene dict: one dielectric (int_ior 1.5, ext_ior 1,
  # transmittance 1) in the glass scenes, one conductor (material none, reflectance 1) in the
  # mirror scenes, and nothing else but diffuse.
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
assert len(glass) == ("glass" in name), glass
assert len(metal) == ("mirror" in name), metal
for b in glass:
    assert (b["int_ior"], b["ext_ior"], b["specular_transmittance"]) == (1.5, 1.0, one), b
for b in metal:
    assert (b["material"], b["specular_reflectance"]) == ("none", one), b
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
  python "$P/render_ref.py" "$s.gltf" --res 64x64 --max-depth "$d" --rr-depth 5 --moments --no-png \
    --spp "$spp" --seed "$seed" --out "refs/$e.exr" 2>&1 | grep -E '^rendered' || true
}

run cornell_mirror_glass    cornell_mirror_glass 8 20000 16384
run cornell_mirror          cornell_mirror       8 21000 16384
run cornell_glass           cornell_glass        8 22000 16384
run cornell_mirror_glass_d2 cornell_mirror_glass 2 23000 4096
run cornell_mirror_glass_d3 cornell_mirror_glass 3 24000 4096
run cornell_mirror_glass_d4 cornell_mirror_glass 4 25000 4096

rm -f refs/*.png
python summarize_refs.py
