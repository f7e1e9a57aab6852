#!/usr/bin/env bash
#SBATCH --job-name=ashlight-shard
#SBATCH --array=0-15
#SBATCH --gres=gpu:1
#SBATCH --cpus-per-task=4
#SBATCH --time=01:00:00
#SBATCH --output=ashlight-shard-%A_%a.log
# One image rendered by a Slurm job array: array task INDEX renders samples INDEX*SPP ..
# INDEX*SPP+SPP-1 (same seed everywhere) to $WORKDIR/shard_INDEX.exr; a merge job that depends on
# the whole array (afterok) writes $WORKDIR/final.exr, equal to one render of SHARDS*SPP spp up to
# float rounding.
#
#   bash assets/scaleout/slurm-array.sh submit [render options...]   # from a login node: submits both
#   sbatch --array=0-$((SHARDS-1)) assets/scaleout/slurm-array.sh     # the array alone (then: merge)
#   bash assets/scaleout/slurm-array.sh merge                         # the merge step alone
#
# Environment (exported to the jobs by sbatch): SHARDS (16; the array range follows it in `submit`),
# SPP (64 per shard), SEED (0), WORKDIR (a folder on a shared file system, default
# $SLURM_SUBMIT_DIR/scaleout or ./scaleout), ASHLIGHT (the binary, default `ashlight` on PATH).
# Render options (scene, --res, estimator switches) are the script's arguments; every shard must get
# the same ones, or merge refuses the shards, naming both files.
# Any batch engine works the same way: the per-index command is the `render` line below
# (k8s-indexed-job.yaml and run-local.sh use the same line).
set -euo pipefail
SHARDS="${SHARDS:-16}"
SPP="${SPP:-64}"
SEED="${SEED:-0}"
WORKDIR="${WORKDIR:-${SLURM_SUBMIT_DIR:-$PWD}/scaleout}"
ASHLIGHT="${ASHLIGHT:-ashlight}"
export SHARDS SPP SEED WORKDIR ASHLIGHT

case "${1:-}" in
  submit)
    shift
    mkdir -p "$WORKDIR"
    array=$(sbatch --parsable --export=ALL --array=0-$((SHARDS - 1)) "$0" "$@")
    merge=$(sbatch --parsable --export=ALL --dependency=afterok:"${array%%;*}" --job-name=ashlight-merge \
      --ntasks=1 --output="$WORKDIR/merge-%j.log" --wrap "bash '$(realpath "$0")' merge")
    echo "submitted array job $array ($SHARDS shards x $SPP spp) and merge job $merge -> $WORKDIR/final.exr"
    ;;
  merge)
    shopt -s nullglob
    shards=("$WORKDIR"/shard_*.exr)
    [ "${#shards[@]}" -eq "$SHARDS" ] || { echo "merge: ${#shards[@]} of $SHARDS shards in $WORKDIR" >&2; exit 1; }
    "$ASHLIGHT" merge "${shards[@]}" -o "$WORKDIR/final.exr"
    ;;
  *)
    INDEX="${SLURM_ARRAY_TASK_ID:?slurm-array.sh: run it with sbatch (or: submit, merge)}"
    mkdir -p "$WORKDIR"
    "$ASHLIGHT" render "$@" --spp-offset $((INDEX * SPP)) --spp "$SPP" --seed "$SEED" -o "$WORKDIR/shard_$INDEX.exr"
    ;;
esac
