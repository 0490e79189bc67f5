#!/usr/bin/env bash
# Long fuzz run of one target (for the figures in docs/results/fuzzing.md): 10 M executions.
#   bash fuzz/run-long.sh <target> [executions] [max input bytes]
# Output in fuzz/out/run/<target>/ (fuzzer_stats, queue, crashes).
set -euo pipefail
cd "$(dirname "$0")"
t=$1
execs=${2:-10000000}
# Inputs past this only slow the run down: 16 KiB is three of the largest
# frames (wire) or two weights files; checkpoints and maps need more.
case $t in wire | weights) maxlen=${3:-16384} ;; *) maxlen=${3:-131072} ;; esac
export AFL_SKIP_CPUFREQ=1 AFL_I_DONT_CARE_ABOUT_MISSING_CRASHES=1 AFL_NO_AFFINITY=1 AFL_NO_UI=1
# Committed crash reproducers stay in the corpus; the long run skips them.
export AFL_IGNORE_SEED_PROBLEMS=1
cargo afl build --release --features afl --bin "$t"
rm -rf "out/run/$t"
mkdir -p out/run
start=$(date +%s)
nice -n 10 cargo afl fuzz -E "$execs" -G "$maxlen" -i "corpus/$t" -o "out/run/$t" "target/release/$t" >"out/run/$t.log" 2>&1
echo "$t: wall $(( $(date +%s) - start )) s" | tee -a "out/run/$t.log"
grep -E '^(run_time|execs_done|execs_per_sec|corpus_count|bitmap_cvg|saved_crashes|saved_hangs|stability|edges_found|total_edges)' "out/run/$t/default/fuzzer_stats"
