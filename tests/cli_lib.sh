# Shared by the CLI tests: `expect CODE PATTERN -- command...` runs the command and checks its
# exit code and that stderr contains PATTERN; on mismatch prints why and sets fail=1.
# The caller sets $tmp (a scratch directory) and fail=0.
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
