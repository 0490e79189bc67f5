#!/usr/bin/env bash
# Reproduces weights/<world>-geodesic5.bin (the 5-channel variant with a
# geodesic distance-to-robot channel). Logs: out/train/<world>-geodesic5.log.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -p objsearch-sim
mkdir -p out/train
for spec in "apartment 24" "office 4"; do
  set -- $spec
  world=$1; every=$2
  /usr/bin/time -v ./target/release/objsearch train --world "$world" --variant geodesic5 --episodes 5000 --seed 1 --train-every "$every" > "out/train/$world-geodesic5.log" 2>&1
done
