#!/usr/bin/env bash
# Regenerate refs/cornell_punctual_64.exr (+ _var.exr, .json): the Mitsuba 3 reference of
# cornell_punctual.gltf at 64x64, 16384 spp in 16 passes (--moments: the variance of the per-pixel
# mean from the passes), max_depth 8, rr_depth 5, box filter. The converter maps the point and spot
# lights 1:1 (cd -> W/sr), spot cutoff = beam = 0.6 rad; it warns only that KHR_materials_specular
# (factor 0 here: Lambertian) is not modelled.
#
#   python3 assets/punctual/make_scene.py && bash assets/punctual/make_reference.sh
#
# Needs the Mitsuba peer (../shared/peers/mitsuba, set up by its setup.sh); $MITSUBA_PEER and
# $MITSUBA_VENV override where the peer and its venv are.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
P="${MITSUBA_PEER:-$ROOT/../shared/peers/mitsuba}"
VENV="${MITSUBA_VENV:-$HOME/.cache/mitsuba-peer/venv}"
. "$VENV/bin/activate"
mkdir -p "$HERE/refs"
python "$P/render_ref.py" "$HERE/cornell_punctual.gltf" --res 64x64 --spp 16384 --moments --seed 1 \
  --no-png --out "$HERE/refs/cornell_punctual_64.exr"
