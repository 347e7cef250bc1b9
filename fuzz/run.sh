#!/usr/bin/env bash
# Runs each libFuzzer target for SECONDS on its corpus: a working corpus in
# BUILD/corpus/TARGET (kept between runs, so coverage accumulates) seeded from
# fuzz/corpus/TARGET. Prints one line per target with its executions; exits 1 if any target
# found a crash, leak, timeout (> 20 s for one input) or out-of-memory (> 2 GiB), whose input
# is left in BUILD/artifacts/. FUZZ_SEED (default 1) fixes libFuzzer's random seed, so a run
# of `make test` repeats the last one (same inputs for the same time budget); FUZZ_SEED=0
# draws a new seed (the long runs).
# Usage: fuzz/run.sh BUILD SECONDS TARGET...
set -u
build="$1"
seconds="$2"
shift 2
src="$(cd "$(dirname "$0")" && pwd)"
# The leak suppressions (lsan.supp) name functions: stacks must be symbolized.
symbolizer=$(command -v llvm-symbolizer || command -v llvm-symbolizer-14 || ls /usr/lib/llvm-14/bin/llvm-symbolizer 2>/dev/null)
[ -n "$symbolizer" ] || { echo "FAIL: fuzz: no llvm-symbolizer (make deps installs llvm-14); lsan.supp needs symbolized stacks"; exit 1; }
export ASAN_SYMBOLIZER_PATH="$symbolizer"
mkdir -p "$build/artifacts"
fail=0
for t in "$@"; do
  work="$build/corpus/$t"
  mkdir -p "$work"
  log="$build/artifacts/$t.log"
  LSAN_OPTIONS="suppressions=$src/lsan.supp" UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1" \
    "$build/bin/$t" -seed="${FUZZ_SEED:-1}" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=20 -print_final_stats=1 \
    -artifact_prefix="$build/artifacts/$t-" "$work" "$src/corpus/$t" >"$log" 2>&1
  rc=$?
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$')
  if [ $rc = 0 ]; then
    echo "fuzz: $t: ${runs:-?} executions in ${seconds} s, corpus $(ls "$work" | wc -l) inputs, no failure"
  else
    echo "FAIL: fuzz: $t exited $rc; the end of its log ($log):"
    grep -v "^#" "$log" | tail -25
    fail=1
  fi
done
exit $fail
