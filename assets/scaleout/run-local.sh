#!/usr/bin/env bash
# One image from N shards, rendered as local processes: the same per-index command as the
# Kubernetes Indexed Job (k8s-indexed-job.yaml) and the Slurm job array (slurm-array.sh), then the
# same merge. A dry run of the scale-out recipe on one machine; tests/scaleout.rs runs it.
#
#   bash assets/scaleout/run-local.sh N SPP [render options...]
#   e.g. bash assets/scaleout/run-local.sh 4 16 --res 64x64 scene.gltf
#
# Shard INDEX renders samples INDEX*SPP .. INDEX*SPP+SPP-1 with the same seed, so the merged image
# (N*SPP spp) equals one render of N*SPP spp up to float rounding.
# Environment: ASHLIGHT (the binary, default `ashlight` on PATH), SEED (default 0), OUT (the folder
# for shard_INDEX.exr and final.exr, default out/scaleout), JOBS (shards run at once, default N).
set -euo pipefail
if [ $# -lt 2 ] || ! [[ $1 =~ ^[1-9][0-9]*$ && $2 =~ ^[1-9][0-9]*$ ]]; then
  echo "usage: $0 N SPP [render options...]   (N shards of SPP samples per pixel each)" >&2
  exit 2
fi
N=$1 SPP=$2
shift 2
ASHLIGHT="${ASHLIGHT:-ashlight}"
SEED="${SEED:-0}"
OUT="${OUT:-out/scaleout}"
JOBS="${JOBS:-$N}"
mkdir -p "$OUT"
rm -f "$OUT"/shard_*.exr "$OUT"/shard_*.png "$OUT"/shard_*.log "$OUT"/shard_*.failed

shard() {  # INDEX [render options...]: the per-index command of every recipe here
  local INDEX=$1
  shift
  "$ASHLIGHT" render "$@" --spp-offset $((INDEX * SPP)) --spp "$SPP" --seed "$SEED" -o "$OUT/shard_$INDEX.exr" \
    > "$OUT/shard_$INDEX.log" 2>&1 || touch "$OUT/shard_$INDEX.failed"
}

for ((INDEX = 0; INDEX < N; INDEX++)); do
  while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do wait -n || true; done
  shard "$INDEX" "$@" &
done
wait
failed=0
for ((INDEX = 0; INDEX < N; INDEX++)); do
  if [ -e "$OUT/shard_$INDEX.failed" ] || [ ! -f "$OUT/shard_$INDEX.exr" ]; then
    echo "run-local: shard $INDEX failed:" >&2
    cat "$OUT/shard_$INDEX.log" >&2
    failed=1
  fi
done
[ "$failed" -eq 0 ] || { echo "run-local: not merging" >&2; exit 1; }
"$ASHLIGHT" merge "$OUT"/shard_*.exr -o "$OUT/final.exr"
echo "run-local: $N shards x $SPP spp merged into $OUT/final.exr"
