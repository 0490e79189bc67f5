#!/usr/bin/env bash
# RWS, PCSS and BBUMS on every third-party map, 50 episodes each, seed 2024,
# object seed 0, with the wall time per map (the README's "Real buildings"
# table). From the repository root:
#   OBJSEARCH_MAPS=../shared/maps OBJSEARCH_MAPS_LARGE=../shared/maps-large bash results/all-maps.sh
set -euo pipefail
bin=target/release/objsearch
cargo build -q --release -p objsearch-sim
mkdir -p results/all-maps
for yaml in "${OBJSEARCH_MAPS:-../shared/maps}"/*/*.yaml "${OBJSEARCH_MAPS_LARGE:-../shared/maps-large}"/*/*.yaml; do
  name=$(basename "$(dirname "$yaml")")
  start=$(date +%s.%N)
  "$bin" eval --world "$yaml" --method rws --method pcss --method bbums --episodes 50 \
    --out "results/all-maps/$name" > "results/all-maps/$name.txt" 2>/dev/null
  end=$(date +%s.%N)
  sr=$(sed -n 5p "results/all-maps/$name.txt" | awk -F'|' '{print $4 "|" $5 "|" $6}')
  f=$(grep -o '|F| = [0-9]*' "results/all-maps/$name.txt" | head -1)
  printf '| %s | %s |%s| %.0f |\n' "$name" "$f" "$sr" "$(echo "$end - $start" | bc)"
done
