#!/usr/bin/env bash
# Regenerate the stability scenes and their Mitsuba 3 references (assets/stability/refs/).
#
#   bash assets/stability/make_references.sh            # everything (~25 min on 2 cores)
#   bash assets/stability/make_references.sh tiny_light grazing_plane   # some scenes
#
# Needs the Mitsuba peer (../shared/peers/mitsuba, set up by its setup.sh). $MITSUBA_PEER and
# $MITSUBA_VENV override where it and its venv are. The commands below are the exact ones that
# made the committed references; the options are also in manifest.json, and summarize_refs.py
# checks that each refs/<scene>.json matches the manifest.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
P="${MITSUBA_PEER:-$HERE/../../../shared/peers/mitsuba}"
VENV="${MITSUBA_VENV:-$HOME/.cache/mitsuba-peer/venv}"
cd "$HERE"
. "$VENV/bin/activate"

python3 make_scenes.py

# Every scene must convert without an approximate mapping ("differs") or any warning, but one: the
# converter ignores KHR_materials_specular, whose specularFactor 0 on every material (checked by
# make_scenes.py) asks for exactly the Lambertian the converter produces for metallic 0.
check() {  # scene.gltf [converter options]
  local log
  log="$(python "$P/gltf2mitsuba.py" "$@" --res 64x64 2>&1 \
         | grep -vE '^gltf2mitsuba: warning: KHR_materials_specular is not modelled and was ignored \[')"
  if grep -qiE "differs|warning" <<<"$log"; then
    echo "$log"; echo "make_references: $1 converts only approximately" >&2; exit 1
  fi
  grep "loaded it" <<<"$log"
}

R="--res 64x64 --max-depth 8 --rr-depth 5 --moments --no-png"
mkdir -p refs
SCENES="${*:-}"
want() { [ -z "$SCENES" ] || [[ " $SCENES " == *" $1 "* ]]; }
run() {  # scene seed spp [extra options]; standard Mitsuba `path` integrator
  local s=$1 seed=$2 spp=$3; shift 3
  want "$s" || return 0
  check "$s.gltf" "$@"
  python "$P/render_ref.py" "$s.gltf" $R --spp "$spp" --seed "$seed" "$@" --out "refs/$s.exr" | grep -v '^RESULT'
}
run_exact() {  # the same with render_ref_exact_shadow.py (see that file: `path` leaks there)
  local s=$1 seed=$2 spp=$3; shift 3
  want "$s" || return 0
  check "$s.gltf" "$@"
  MITSUBA_PEER="$P" python render_ref_exact_shadow.py "$s.gltf" $R --spp "$spp" --seed "$seed" "$@" \
    --out "refs/$s.exr" | grep -v '^RESULT'
}

run cornell_unit        0    16384
run tiny_light          1000 16384
run huge_dim_light      2000 16384
run_exact occluded_light 3000 262144
run grazing_plane       4000 16384 --constant-env 1
run cornell_scale_1e-3  5000 16384
run cornell_scale_1e4   6000 16384
run cornell_slivers     7000 16384
run cornell_coincident  8000 16384
run small_opening       9000 262144 --constant-env 10

rm -f refs/*.png
python summarize_refs.py
