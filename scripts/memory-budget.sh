#!/usr/bin/env bash
# Measure every board's firmware memory and check it against memory-budget.md.
# The boards are the folders of firmware/boards/ (memory_budget.py --boards
# lists them with their ELFs: the default board's in target/, every other's
# in target/<board>/). Builds each board's release ELF, runs the QEMU HIL
# tests (which record each board's stack high-water mark in
# target/hil-stats-<board>.json), then prints one set of tables per board.
# Exits 1 if any board is over its budget.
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
boards=$(python3 scripts/memory_budget.py --boards)
fw=(build -q -p objsearch-firmware --release --target thumbv7em-none-eabihf)
while read -r board elf args; do
  # shellcheck disable=SC2086 # the cargo arguments, split on purpose
  cargo "${fw[@]}" $args
done <<< "$boards"
if [ -z "${SKIP_HIL:-}" ]; then
  cargo test -q -p objsearch-tests --test hil qemu_firmware_decides_like_native
fi
status=0
while read -r board elf args; do
  stats="target/hil-stats-$board.json"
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
done <<< "$boards"
exit $status
