#!/usr/bin/env bash
# Regenerate the specular scenes and their Mitsuba 3 references (assets/specular/refs/).
#
#   bash assets/specular/make_references.sh                      # everything (~4 min on 2 cores)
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
  case "$1" in *glass*) grep -qF "'glass': dielectric(ior=1.5/1, T x [1, 1, 1])" <<<"$log" ;; esac
  case "$1" in *mirror*) grep -qF "'mirror': conductor(none x [1, 1, 1])" <<<"$log" ;; esac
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
