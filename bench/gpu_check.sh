#!/usr/bin/env bash
# The GPU checks of the baker, for a lent device machine (not CI; docs/benchmarks.md): builds
# the GL side, runs the GL tests on the NVIDIA EGL device platform (RAD_TEST_GPU=0), bakes the
# demo with `rad-baker bake --gpu 0` and runs `rad-bench bake-transport --quick --gpu 0`.
# Sized for under 10 minutes on a 16-core machine with one GPU. Results go to $OUT (the device
# tool's folder) or out/gpu_check: device.txt, build.log, gl_tests.log, demo/report.json,
# bench/bake_transport.{csv,json,png}, summary.txt.
# Usage: bench/gpu_check.sh [BUILD_DIR]   (default build-gpu)
set -uo pipefail
cd "$(dirname "$0")/.."
build=${1:-build-gpu}
out=${OUT:-out/gpu_check}
mkdir -p "$out"
summary="$out/summary.txt"
: > "$summary"
note() { echo "$*" | tee -a "$summary"; }

{ if command -v nvidia-smi > /dev/null; then nvidia-smi -L; else echo "no nvidia-smi"; fi
  echo "cores: $(nproc)"; grep -m1 'model name' /proc/cpuinfo; } > "$out/device.txt" 2>&1
note "device: $(head -1 "$out/device.txt")"
if ! cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo > "$out/build.log" 2>&1 ||
   ! timeout 420 ninja -C "$build" -j "$(nproc)" rad-baker rad-bench gl_form_factor_test \
       gl_bake_test gl_transport_test >> "$out/build.log" 2>&1; then
  note "build failed (tail of $out/build.log):"
  tail -20 "$out/build.log" | tee -a "$summary"
  exit 1
fi
note "build: ok"
status=0
for t in gl_form_factor_test gl_transport_test gl_bake_test; do
  if RAD_TEST_GPU=0 timeout 120 "$build/bin/$t" >> "$out/gl_tests.log" 2>&1; then
    note "$t: passed"
  else
    note "$t: FAILED (see gl_tests.log)"; status=1
  fi
done
if timeout 120 "$build/bin/rad-baker" bake scenes/cornell_box/cornell_box.obj \
     --spec scenes/cornell_box/demo_spec.json --gpu 0 --out "$out/demo" > "$out/demo.log" 2>&1; then
  note "demo bake: $(python3 -c "import json; r = json.load(open('$out/demo/report.json')); \
t = r['transport']; print('GL_RENDERER', r['gl']['renderer'], '| bake', round(r['timing']['bake_seconds'], 2), \
's | captures', t['rows_kept'] + t['rows_not_kept'], 'in', round(t['capture_seconds'], 2), 's')" 2>&1)"
else
  note "demo bake: FAILED (see demo.log)"; status=1
fi
if timeout 180 "$build/bin/rad-bench" bake-transport --quick --gpu 0 --out "$out/bench" \
     > "$out/bench.log" 2>&1; then
  grep -E '^(device|transport_case)' "$out/bench.log" | tee -a "$summary" > /dev/null
  note "bake-transport: ok"
else
  note "bake-transport: FAILED (see bench.log)"; status=1
fi
exit $status
