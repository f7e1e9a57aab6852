#!/usr/bin/env bash
# Regenerate the default scene's Mitsuba 3 reference, assets/cornell/ref_cornell_256.exr:
# 256x256, 32768 spp, max_depth 8, rr_depth 5, box filter, rendered by the Mitsuba peer from
# assets/cornell/cornell.gltf, then converted to half floats with ZIP compression (lossless) so the
# repository stays lean (about 300 KB instead of 786 KB of float32 that hardly compresses).
#
#   bash assets/cornell/make_reference.sh            # render (~10 min on 2 cores at ~4 Msamples/s) + convert
#   bash assets/cornell/make_reference.sh --convert FLOAT32.exr   # convert an existing render only
#
# The committed file was made with `--convert ../shared/refs/cornell/ref_cornell_256.exr`: that
# shared reference is the output of this same render command (Mitsuba 3.9.1 llvm_ad_rgb, 32768 spp
# at 256x256, on the same scene: the shared refs/cornell/cornell.gltf has this geometry, materials
# and camera, and the converter maps our KHR_materials_specular specularFactor 0 to the same
# Lambertian `diffuse`). The converter prints the worst relative rounding (<= 2^-11 = 4.9e-4) and the
# change of the image means; tests/cornell_reference.rs checks that bound against its tolerances.
#
# Needs the Mitsuba peer (../shared/peers/mitsuba, set up by its setup.sh) for the render and its venv
# (numpy, OpenEXR) for the conversion (exr_to_half.py). $MITSUBA_PEER and $MITSUBA_VENV override where
# the peer and its venv are.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
OUT="$HERE/ref_cornell_256.exr"

P="${MITSUBA_PEER:-$ROOT/../shared/peers/mitsuba}"
VENV="${MITSUBA_VENV:-$HOME/.cache/mitsuba-peer/venv}"
. "$VENV/bin/activate"
export MITSUBA_PEER="$P"

convert() {  # float32.exr
  python "$HERE/exr_to_half.py" "$1" "$OUT"
}

if [ "${1:-}" = "--convert" ]; then
  [ -f "${2:-}" ] || { echo "usage: $0 --convert FLOAT32.exr" >&2; exit 2; }
  convert "$2"
  exit 0
fi

TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
python3 "$HERE/make_cornell.py"
python "$P/render_ref.py" "$HERE/cornell.gltf" --res 256x256 --spp 32768 --max-depth 8 --rr-depth 5 \
  --no-png --out "$TMP/ref_cornell_256.exr"
convert "$TMP/ref_cornell_256.exr"
