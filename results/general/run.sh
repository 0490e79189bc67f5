#!/usr/bin/env bash
# The general BBDPS network (weights/general.bin, trained only on generated
# floor plans) against BBUMS (min-max, the stronger reading) and PCSS on every
# third-party map: 100 episodes each, seed 2024, object seed 0. From the
# repository root:  bash results/general/run.sh results/general
# Maps come from OBJSEARCH_MAPS / OBJSEARCH_MAPS_LARGE (default ../shared/...).
# Then: python3 scripts/pairwise.py bbums bbdps-general results/general/*/episodes.csv
set -euo pipefail
out="${1:?usage: run.sh OUT_DIR [eval options]}"
shift
bin=target/release/objsearch
cargo build -q --release -p objsearch-sim
mkdir -p "$out"
for yaml in "${OBJSEARCH_MAPS:-../shared/maps}"/*/*.yaml "${OBJSEARCH_MAPS_LARGE:-../shared/maps-large}"/*/*.yaml; do
  name=$(basename "$(dirname "$yaml")")
  "$bin" eval --world "$yaml" --method pcss --method bbums --method bbdps-general --episodes "${EPISODES:-100}" "$@" \
    --out "$out/$name" > "$out/$name.txt" 2>/dev/null
  sed -n 5p "$out/$name.txt"
done
