# Shared by the shell tests (tests/*.sh, deploy/smoke.sh). The caller sets $tmp (a scratch
# directory) and fail=0, or calls `scratch`.

# `scratch`: a new scratch directory in $tmp, an empty array `pids` for the processes the test
# starts, fail=0; at exit every process in `pids` is killed (SIGKILL) and $tmp removed
# (KEEP_TMP=1 keeps it and prints where, for a look at the logs).
scratch() {
  tmp=$(mktemp -d)
  pids=()
  fail=0
  trap scratch_cleanup EXIT
}
scratch_cleanup() {
  for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null; done
  wait 2>/dev/null
  if [ -n "${KEEP_TMP:-}" ]; then echo "kept $tmp"; else rm -rf "$tmp"; fi
}
# `expect CODE PATTERN -- command...` runs the command and checks its exit code and that
# stderr contains PATTERN; on mismatch prints why and sets fail=1.
expect() {
  local code="$1" pattern="$2"
  shift 3
  "$@" >"$tmp/out" 2>"$tmp/err"
  local got=$?
  if [ "$got" != "$code" ] || ! grep -q -- "$pattern" "$tmp/err"; then
    echo "FAIL: $* -> exit $got (want $code), stderr:"; cat "$tmp/err"; fail=1
  else
    echo "ok: exit $got: $(grep -m1 -- "$pattern" "$tmp/err")"
  fi
}

# `check DESCRIPTION command...`: "ok: DESCRIPTION" when the command succeeds, else "FAIL:",
# its output, and fail=1.
check() {
  local what="$1"
  shift
  if "$@" >"$tmp/check.out" 2>&1; then echo "ok: $what"; else echo "FAIL: $what"; cat "$tmp/check.out"; fail=1; fi
}

# `metrics_address LOG`: the /metrics address the last rad-server logging to LOG bound
# (its `event=metrics address=HOST:PORT` line).
metrics_address() {
  grep -o 'event=metrics address=[0-9.:]*' "$1" | tail -1 | cut -d= -f3
}
