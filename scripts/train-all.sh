#!/usr/bin/env bash
# Reproduces weights/office.bin and weights/apartment.bin (and their
# .float.json references). Resumable: rerun with RESUME=1 to continue from the
# checkpoints in out/train/. Logs go to out/train/<world>.log.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -p objsearch-sim
mkdir -p out/train
for spec in "office 4" "apartment 24"; do
  set -- $spec
  world=$1; every=$2
  args=(train --world "$world" --episodes 5000 --seed 1 --train-every "$every")
  if [ "${RESUME:-0}" = 1 ] && [ -f "out/train/$world-paper4/checkpoint.json" ]; then
    args+=(--resume "out/train/$world-paper4/checkpoint.json")
  fi
  /usr/bin/time -v ./target/release/objsearch "${args[@]}" > "out/train/$world.log" 2>&1
done
