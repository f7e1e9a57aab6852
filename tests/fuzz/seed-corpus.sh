#!/usr/bin/env bash
# Seed the fuzz corpus with the repository's own scenes (.gltf text with embedded buffers, and the
# test suite's generated .glb files if present). Run from the repository root.
set -euo pipefail
corpus=tests/fuzz/corpus/load_gltf
mkdir -p "$corpus"
for f in assets/*/*.gltf assets/*/*.glb; do
  [ -f "$f" ] && cp "$f" "$corpus/$(basename "$f")"
done
echo "seeded $(ls "$corpus" | wc -l) files into $corpus"
