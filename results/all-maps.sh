#!/usr/bin/env bash
# RWS, PCSS and BBUMS on every third-party map, 50 episodes each, seed 2024,
# object seed 0, with the wall time per map (docs/results/real-maps.md
# and docs/results/clusters.md). From the repository root:
#   bash results/all-maps.sh results/all-maps                       # default (rebuild)
#   bash results/all-maps.sh results/all-maps-split --config config/split.toml  # the split refinement
# Maps come from OBJSEARCH_MAPS / OBJSEARCH_MAPS_LARGE (default ../shared/...).
set -euo pipefail
out="${1:?usage: all-maps.sh OUT_DIR [eval options]}"
shift
bin=target/release/objsearch
cargo build -q --release -p objsearch-sim
mkdir -p "$out"
for yaml in "${OBJSEARCH_MAPS:-../shared/maps}"/*/*.yaml "${OBJSEARCH_MAPS_LARGE:-../shared/maps-large}"/*/*.yaml; do
  name=$(basename "$(dirname "$yaml")")
  start=$(date +%s.%N)
  "$bin" eval --world "$yaml" --method rws --method pcss --method bbums --episodes 50 "$@" \
    --out "$out/$name" > "$out/$name.txt" 2>/dev/null
  end=$(date +%s.%N)
  sr=$(sed -n 5p "$out/$name.txt" | awk -F'|' '{print $4 "|" $5 "|" $6}')
  f=$(grep -o '|F| = [0-9]*' "$out/$name.txt" | head -1)
  printf '| %s | %s |%s| %.0f |\n' "$name" "$f" "$sr" "$(echo "$end - $start" | bc)"
done
