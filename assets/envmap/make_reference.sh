#!/usr/bin/env bash
# Regenerate the Mitsuba 3 reference of the environment-map orientation test (tests/env_map.rs):
# assets/envmap/env_spheres.gltf lit by assets/envmap/env_asym_64x32.exr (both written by
# make_env_scene.py), 64x64, 8192 spp in 16 passes, max_depth 8, rr_depth 5, box filter, the peer's
# default environment convention (glTF orientation, texel-centred rows), with the variance of the mean
# (--moments), ZIP-compressed (lossless):
#   ref_env_64.exr      the mean, as half floats (../cornell/exr_to_half.py; worst rounding 4.9e-4,
#                       which tests/env_map.rs adds to the variance)
#   ref_env_64_var.exr  the variance of the mean, float32 (as half floats most of it, ~1e-9, would
#                       flush to zero)
#   ref_env_64_rot90*.exr  the same with the peer's --env-rotate 90, at 2048 spp (the rotation's sign)
# Measured: 16 s on 2 cores (Mitsuba 3.9.1 llvm_ad_rgb, 2.4 Msamples/s).
#
# Needs the Mitsuba peer (../shared/peers/mitsuba) and its venv; $MITSUBA_PEER and $MITSUBA_VENV
# override where they are.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
P="${MITSUBA_PEER:-$ROOT/../shared/peers/mitsuba}"
VENV="${MITSUBA_VENV:-$HOME/.cache/mitsuba-peer/venv}"
. "$VENV/bin/activate"
export MITSUBA_PEER="$P"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
python "$HERE/make_env_scene.py"
python "$P/render_ref.py" "$HERE/env_spheres.gltf" --envmap "$HERE/env_asym_64x32.exr" --res 64x64 --spp 8192 \
  --max-depth 8 --rr-depth 5 --moments --no-png --out "$TMP/ref.exr"
python "$P/render_ref.py" "$HERE/env_spheres.gltf" --envmap "$HERE/env_asym_64x32.exr" --env-rotate 90 --res 64x64 \
  --spp 2048 --max-depth 8 --rr-depth 5 --moments --no-png --out "$TMP/ref_rot90.exr"
for k in "" _rot90; do
python "$ROOT/assets/cornell/exr_to_half.py" "$TMP/ref$k.exr" "$HERE/ref_env_64$k.exr"
python - "$TMP/ref${k}_var.exr" "$HERE/ref_env_64${k}_var.exr" <<'PY'
import sys
import numpy as np
import OpenEXR
sys.path.insert(0, __import__("os").environ["MITSUBA_PEER"])
import metrics
var = metrics.read_exr(sys.argv[1]).astype(np.float32)
with OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}, {"RGB": var}) as f:
    f.write(sys.argv[2])
PY
done
