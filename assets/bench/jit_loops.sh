#!/usr/bin/env bash
# Where a running megakernel spends its time, by the loops of its JIT code (README "Speed", the fifth
# sampling): samples the render with `perf record -e cpu-clock`, disassembles lavapipe's JIT code from
# the live process with gdb, and prints each loop of the kernel's hottest function (found by its back
# edges) with its share of the samples, in address order, which is the kernel's source order:
#   assets/bench/jit_loops.sh BIN [render args...]
# e.g. assets/bench/jit_loops.sh target/release/ashlight /path/to/scene.gltf --res 128x128
# Needs perf and gdb, and ptrace rights over the child (root, or kernel.yama.ptrace_scope=0). Set
# VK_ICD_FILENAMES for another lavapipe. No timers are compiled in, so nothing lands in a "rest".
set -euo pipefail
bin=$1
shift
out=$(mktemp -d /tmp/jit_loops.XXXXXX)
"$bin" render "$@" --spp 100000 -o "$out/long.exr" >"$out/render.log" 2>&1 &
pid=$!
trap "kill $pid 2>/dev/null || true" EXIT
sleep 6  # start-up and the pipeline's compilation
kill -0 $pid 2>/dev/null || { echo "jit_loops: the render ended early:" >&2; cat "$out/render.log" >&2; exit 1; }
perf record -q -e cpu-clock -F 4000 -p $pid -o "$out/perf.data" -- sleep 8 >/dev/null 2>&1
# lavapipe's JIT code: anonymous executable mappings.
grep -E ' r-xp 00000000 00:00 0 *$' /proc/$pid/maps | awk '{print $1}' >"$out/maps.txt" || true
[ -s "$out/maps.txt" ] || { echo "jit_loops: no JIT code mapping found in the process" >&2; exit 1; }
while read -r range; do
  a=$((16#${range%-*})); b=$((16#${range#*-}))
  timeout 200 gdb -p $pid -batch -ex 'set pagination off' -ex "x/$(((b - a) / 3))i $a" 2>/dev/null |
    grep -E '^ *0x' >"$out/dis_0x${range%-*}.txt" || true
done <"$out/maps.txt"
kill $pid
perf script -i "$out/perf.data" -F ip 2>/dev/null >"$out/ips.txt"
python3 "$(dirname "$0")/jit_loops.py" "$out"
echo "(raw data: $out)"
