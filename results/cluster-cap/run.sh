#!/usr/bin/env bash
# The cluster-cap study of issue 11.5: RWS, PCSS and BBUMS on willow_full,
# 100 episodes per method, two seeds, at cluster caps 128, 256 and 512, with
# the split refinement (the default when the study was run). Since the
# cluster labels became u8 (two planes, one for the level built ahead) the
# host holds at most 254 clusters, so this script now runs caps 128 and
# 254 (`cap<N>.toml`: `search.cluster.max_clusters` and `refinement`); the
# committed cap256/cap512 outputs are from commit 02cad27.
#   bash results/cluster-cap/run.sh   (from the repository root; needs OBJSEARCH_MAPS_LARGE)
set -euo pipefail
maps="${OBJSEARCH_MAPS_LARGE:-../shared/maps-large}"
bin=target/release/objsearch
cargo build -q --release -p objsearch-sim
for cap in 128 254; do
  for seed in 2024 7; do
    out="results/cluster-cap/cap$cap-seed$seed"
    /usr/bin/time -f "%e s wall" "$bin" eval --world "$maps/willow_full/willow-full.yaml" \
      --method rws --method pcss --method bbums --episodes 100 --seed "$seed" \
      --config "results/cluster-cap/cap$cap.toml" --out "$out" > "$out.txt" 2> "$out.time"
  done
done
