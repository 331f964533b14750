#!/usr/bin/env bash
# The shipped scenes' frames of a checkout, as sha256 sums: a refactor must leave them byte-identical.
# usage: tools/frame_hashes.sh TREE OUT   (TREE: a checkout, e.g. a `git worktree add` of the commit before;
# OUT: a new folder). Runs droplet, dam_break, cube_to_sphere and teardrops (30 frames) on the CPU with 2
# threads, using this checkout's .venv with PYTHONPATH=TREE, and writes OUT/hashes.txt. Compare two runs:
#   diff <(cut -c1-64 A/hashes.txt) <(cut -c1-64 B/hashes.txt)
set -euo pipefail
TREE=$(cd "$1" && pwd); OUT=$2
PY="$(cd "$(dirname "$0")/.." && pwd)/.venv/bin/python"
mkdir -p "$OUT"; OUT=$(cd "$OUT" && pwd)
cd "$TREE"
for s in droplet dam_break cube_to_sphere teardrops; do
  extra=(); [ "$s" = teardrops ] && extra=(--frames 30)
  scene="meniscus/scenes/$s.toml"; [ -f "$scene" ] || scene="scenes/$s.toml"  # before the scenes were package data
  PYTHONPATH="$TREE" "$PY" -m meniscus.cli run "$scene" --out "$OUT/$s" --device cpu \
    --set simulation.threads=2 "${extra[@]}" > "$OUT/$s.log" 2>&1
done
cd "$OUT"; find . -name '*.ply' | sort | xargs sha256sum > hashes.txt
wc -l < hashes.txt
