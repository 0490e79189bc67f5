#!/usr/bin/env bash
# Reproduces the committed BBDPS weights into the weights store (weights/,
# files named by the one rule, objsearch_core::dqn::WeightsName):
#   scripts/train-all.sh            -> office and apartment, paper4 (int8 + float reference)
#   scripts/train-all.sh geodesic5  -> office and apartment, geodesic5
# `objsearch train` exports through the store; `objsearch weights` lists and
# checks what it wrote (the last step here), so this script never spells a
# weights file name.
# Resumable: RESUME=1 continues from the checkpoints in out/train/<world>-<variant>/.
# Logs: out/train/<world>-<variant>.log.
set -euo pipefail
cd "$(dirname "$0")/.."
variant=${1:-paper4}
cargo build --release -p objsearch-sim
objsearch=./target/release/objsearch
mkdir -p out/train
for spec in "office 4" "apartment 12"; do
  set -- $spec
  world=$1; every=$2
  out="out/train/$world-$variant"
  args=(train --world "$world" --variant "$variant" --episodes 5000 --seed 1 --train-every "$every" --out "$out")
  if [ "${RESUME:-0}" = 1 ] && [ -f "$out/checkpoint.json" ]; then
    args+=(--resume "$out/checkpoint.json")
  fi
  /usr/bin/time -v "$objsearch" "${args[@]}" > "$out.log" 2>&1
done
"$objsearch" weights --world office --world apartment --variant "$variant"
