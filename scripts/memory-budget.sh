#!/usr/bin/env bash
# Measure the firmware's memory and check it against memory-budget.md:
# builds the release ELF, runs the QEMU HIL test (which records the stack
# high-water mark in target/hil-stats.json), then prints the tables.
#   bash scripts/memory-budget.sh            # measure, print, check
#   SKIP_HIL=1 bash scripts/memory-budget.sh # reuse target/hil-stats.json
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -q -p objsearch-firmware --release --target thumbv7em-none-eabihf
if [ -z "${SKIP_HIL:-}" ]; then
  cargo test -q -p objsearch-tests --test hil qemu_firmware_decides_like_native
fi
stack=$(python3 -c 'import json; print(json.load(open("target/hil-stats.json"))["stack_used"])')
python3 scripts/memory_budget.py target/thumbv7em-none-eabihf/release/objsearch-firmware \
  --stack "$stack" --check memory-budget.md
