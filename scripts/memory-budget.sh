#!/usr/bin/env bash
# Measure both boards' firmware memory and check it against memory-budget.md:
# builds each board's release ELF (the f405's in target/, the m7's in
# target/m7/), runs the QEMU HIL tests (which record each board's stack
# high-water mark in target/hil-stats-<board>.json), then prints one set of
# tables per board. Exits 1 if either board is over its budget.
#   bash scripts/memory-budget.sh            # measure, print, check
#   SKIP_HIL=1 bash scripts/memory-budget.sh # reuse target/hil-stats-*.json
# The m7's HIL run needs the maps-large folder (OBJSEARCH_MAPS_LARGE; by
# default ../shared/maps-large beside the clone, as in CI).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -z "${OBJSEARCH_MAPS_LARGE:-}" ] && [ -d ../shared/maps-large ]; then
  OBJSEARCH_MAPS_LARGE="$(pwd)/../shared/maps-large"
  export OBJSEARCH_MAPS_LARGE
fi
fw=(build -q -p objsearch-firmware --release --target thumbv7em-none-eabihf)
cargo "${fw[@]}"
cargo "${fw[@]}" --no-default-features --features board-m7,semihosting --target-dir target/m7
if [ -z "${SKIP_HIL:-}" ]; then
  cargo test -q -p objsearch-tests --test hil qemu_firmware_decides_like_native
fi
status=0
for board in f405 m7; do
  stats="target/hil-stats-$board.json"
  elf=target/thumbv7em-none-eabihf/release/objsearch-firmware
  [ "$board" = m7 ] && elf=target/m7/thumbv7em-none-eabihf/release/objsearch-firmware
  echo
  echo "### $board ($elf)"
  echo
  if [ ! -f "$stats" ]; then
    echo "$stats is missing: run the HIL test (cargo test -p objsearch-tests --test hil qemu; the m7's needs OBJSEARCH_MAPS_LARGE)" >&2
    status=1
    continue
  fi
  stack=$(python3 -c "import json; print(json.load(open('$stats'))['stack_used'])")
  python3 scripts/memory_budget.py "$elf" --board "$board" --stack "$stack" \
    --check memory-budget.md || status=1
done
exit $status
