#!/usr/bin/env bash
# Device-kernel instructions per sample per pixel on lavapipe, deterministic (the README's "Speed"):
#   assets/bench/kernel_instructions.sh BIN LABEL [render args...]
# e.g. assets/bench/kernel_instructions.sh target/release/ashlight main --res 64x64
# Counts, under callgrind with one file per thread, only the instructions in JIT code (no object) over
# all threads: the kernels and the texel-fetch helpers the driver compiles beside them. Counts in
# libvulkan_lvp.so (the driver's own host-side work) and the whole-process count are not repeatable
# (the former varied by up to 20 M instructions between runs of one binary; the host's waits spin
# while the machine is busy). Reports (48 spp - 16 spp) / 32,
# which cancels start-up and shader compilation; a warm-up render fills the SPIR-V cache first.
# --dispatch-seconds 1000: dispatches of 1, 2, 4, ... samples, the same in every run (the default
# sizes them by measured time, which under callgrind is not repeatable).
# Set VK_ICD_FILENAMES to measure another driver. Needs valgrind (callgrind_annotate).
bin=$1; label=$2; shift 2
$bin render "$@" --dispatch-seconds 1000 --spp 1 -o /tmp/kernel_instructions_warm.exr >/dev/null 2>&1
declare -A k
for spp in 16 48; do
  rm -f /tmp/kernel_instructions_${label}_$spp.out*
  valgrind --tool=callgrind --separate-threads=yes --callgrind-out-file=/tmp/kernel_instructions_${label}_$spp.out $bin render "$@" --dispatch-seconds 1000 --spp $spp -o /tmp/kernel_instructions_${label}.exr >/dev/null 2>&1
  tot=0
  for f in /tmp/kernel_instructions_${label}_$spp.out-*; do
    n=$(callgrind_annotate --inclusive=no --threshold=100 $f 2>/dev/null | grep -E "^\s*[0-9,]+ " | grep -F "[???]" | awk '{gsub(",","",$1); s+=$1} END {printf "%d", s+0}')
    tot=$((tot + n))
  done
  k[$spp]=$tot
done
echo "$label: $(( (k[48] - k[16]) / 32 )) kernel instructions per spp (${k[16]} @16, ${k[48]} @48)"
