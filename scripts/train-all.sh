#!/usr/bin/env bash
# Reproduces the committed BBDPS weights:
#   scripts/train-all.sh            -> weights/{office,apartment}.bin (+ .float.json)
#   scripts/train-all.sh geodesic5  -> weights/{office,apartment}-geodesic5.bin (+ .float.json)
# Resumable: RESUME=1 continues from the checkpoints in out/train/.
# Logs: out/train/<world>-<variant>.log.
set -euo pipefail
cd "$(dirname "$0")/.."
variant=${1:-paper4}
cargo build --release -p objsearch-sim
mkdir -p out/train
for spec in "office 4" "apartment 24"; do
  set -- $spec
  world=$1; every=$2
  args=(train --world "$world" --variant "$variant" --episodes 5000 --seed 1 --train-every "$every")
  ck="out/train/$world-$variant/checkpoint.json"
  if [ "${RESUME:-0}" = 1 ] && [ -f "$ck" ]; then
    args+=(--resume "$ck")
  fi
  /usr/bin/time -v ./target/release/objsearch "${args[@]}" > "out/train/$world-$variant.log" 2>&1
done
