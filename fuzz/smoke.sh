#!/usr/bin/env bash
# Fuzz smoke test for CI: build the four cargo-afl targets and run each for
# a few seconds from its committed corpus; exit non-zero if the build fails,
# a corpus file crashes (AFL refuses to start) or the fuzzer saves a crash.
#
#   bash fuzz/smoke.sh               # 4 targets x 12 s (under 60 s of fuzzing)
#   FUZZ_SECS=5 bash fuzz/smoke.sh wire weights   # some targets, 5 s each
#
# Needs cargo-afl 0.18.2 (installed here if missing: `cargo install
# cargo-afl`, which also builds AFL++ with the system C compiler). Works on
# the pinned stable toolchain; no nightly. Findings are kept in
# fuzz/out/smoke/<target>/ for inspection.
set -euo pipefail
cd "$(dirname "$0")"

SECS=${FUZZ_SECS:-12}
TARGETS=("$@")
[ ${#TARGETS[@]} -gt 0 ] || TARGETS=(wire weights rosmap checkpoint)

if ! cargo afl --version >/dev/null 2>&1; then
    echo "fuzz: installing cargo-afl 0.18.2"
    cargo install cargo-afl --version 0.18.2 --locked
fi

cargo afl build --release --features afl --bins

# Containers: no CPU governor to check, core dumps may be piped elsewhere,
# no free core to bind to; no interactive screen.
export AFL_SKIP_CPUFREQ=1 AFL_I_DONT_CARE_ABOUT_MISSING_CRASHES=1 AFL_NO_AFFINITY=1
export AFL_NO_UI=1 AFL_QUIET=1

status=0
for t in "${TARGETS[@]}"; do
    out="out/smoke/$t"
    rm -rf "$out"
    mkdir -p "$out"
    echo "fuzz: $t for ${SECS} s"
    if ! cargo afl fuzz -V "$SECS" -i "corpus/$t" -o "$out" "target/release/$t" \
        >"$out/afl.log" 2>&1; then
        echo "fuzz: $t: afl-fuzz failed (a corpus file crashes or hangs?); last lines:"
        tail -n 20 "$out/afl.log"
        status=1
        continue
    fi
    stats="$out/default/fuzzer_stats"
    crashes=$(awk -F: '/^saved_crashes/ {gsub(/ /, "", $2); print $2}' "$stats")
    execs=$(awk -F: '/^execs_done/ {gsub(/ /, "", $2); print $2}' "$stats")
    echo "fuzz: $t: $execs executions, $crashes crashes"
    if [ "${crashes:-1}" != 0 ]; then
        ls "$out/default/crashes"
        status=1
    fi
done
exit $status
