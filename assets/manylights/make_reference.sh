#!/usr/bin/env bash
# Regenerate the many-light scene and its reference, assets/manylights/{manylights.glb,
# ref_manylights_64.exr}: 64x64, 4096 spp, seed 99 (the tests and charts use other seeds),
# max depth 8, rendered by ashlight itself with --light-sampler bvh (no independent renderer handles
# 10^4 emitters in reasonable time here; both samplers are unbiased, which tests/light_bvh.rs checks
# on this scene, and the default sampler also matches the Mitsuba reference of the Cornell box), then
# converted to half floats with ZIP compression by assets/cornell/exr_to_half.py (worst relative
# rounding 2^-11, far below the errors at the spp it is compared with).
#
#   bash assets/manylights/make_reference.sh     # ~5 min on the 2-core machine with lavapipe
#
# Needs a release build (cargo build --release; $ASHLIGHT overrides the binary) and the Mitsuba
# peer's venv for the conversion (numpy, OpenEXR; $MITSUBA_VENV overrides where it is).
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
BIN="${ASHLIGHT:-${CARGO_TARGET_DIR:-$ROOT/target}/release/ashlight}"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
python3 "$HERE/make_manylights.py" "$HERE/manylights.glb"
"$BIN" render "$HERE/manylights.glb" --res 64x64 --spp 4096 --seed 99 --light-sampler bvh --aov -o "$TMP/ref.exr"
. "${MITSUBA_VENV:-$HOME/.cache/mitsuba-peer/venv}/bin/activate"
export MITSUBA_PEER="${MITSUBA_PEER:-$ROOT/../shared/peers/mitsuba}"
python "$ROOT/assets/cornell/exr_to_half.py" "$TMP/ref.exr" "$HERE/ref_manylights_64.exr"
