#!/usr/bin/env bash
# Reproduces the committed general BBDPS network (weights/general.bin and
# weights/general.float.json): trained only on generated floor plans
# generated:1000 .. generated:1199 (sides 15-64 cells), never on the
# built-in worlds or any third-party map. Evaluation maps use other seeds.
# Resumable: RESUME=1 continues from out/train/general-paper4/checkpoint.json.
# Log: out/train/general-paper4.log. Writes into out/weights (copy to
# weights/ after checking it: `objsearch weights`).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -p objsearch-sim
# Defaults reproduce the committed net; MAPS, MAX_SIDE, EPISODES, EVERY and
# OUT override them for experiments (e.g. the larger run in docs/guide/training.md).
out=${OUT:-out/train/general-paper4}
args=(train --general --maps "${MAPS:-200}" --map-seed 1000 --max-side "${MAX_SIDE:-64}" --episodes "${EPISODES:-5000}" --seed 1 --train-every "${EVERY:-8}" --out "$out" --weights "${WEIGHTS:-out/weights}")
if [ "${RESUME:-0}" = 1 ] && [ -f "$out/checkpoint.json" ]; then
  args+=(--resume "$out/checkpoint.json")
fi
mkdir -p out/train
/usr/bin/time -v ./target/release/objsearch "${args[@]}" >> "$out.log" 2>&1
