#!/usr/bin/env bash
# Hardening of rad-server against jobs that would take it down, with real processes on
# loopback (issue 15, docs/service.md "Limits"):
# - under a 4 GiB address-space limit (the Kubernetes base's memory limit), a Cornell box with
#   0.2 mm texels and 8192² pages (~50 M texels) is refused at submit with an error naming
#   bake.texel_size, and the server keeps serving (it used to be accepted, abort in the
#   planner with std::bad_alloc, and abort again at every restart);
# - a job whose planning the server dies in (SIGKILL) fails after --max-plan-starts starts
#   instead of looping; a graceful restart (SIGTERM) gives its start back.
# Usage: hardening_test.sh BUILD_BIN_DIR SOURCE_DIR
set -u
bin="$1"
src="$2"
. "$(dirname "$0")/cli_lib.sh"
scratch
scene="$src/scenes/cornell_box/cornell_box.obj"

start_server() {  # start_server DATA [args]: sets server_pid, addr
  local data="$1"
  shift
  rm -f "$tmp/ready"
  (ulimit -v 4194304 && exec "$bin/rad-server" --listen 127.0.0.1:0 --data "$data" \
    --ready-file "$tmp/ready" "$@") >>"$tmp/server.log" 2>&1 &
  server_pid=$!
  pids+=("$server_pid")
  for _ in $(seq 1 200); do [ -s "$tmp/ready" ] && break; sleep 0.05; done
  addr=$(cat "$tmp/ready")
}
wait_log() {  # wait_log PATTERN: until the server log has it (30 s)
  for _ in $(seq 1 300); do grep -q -- "$1" "$tmp/server.log" && return 0; sleep 0.1; done
  echo "FAIL: no '$1' in the server log"; tail -5 "$tmp/server.log"; fail=1
  return 1
}

# --- A texel count the server cannot hold is refused at submit ---
start_server "$tmp/d1"
printf '{"bake": {"texel_size": 0.2, "max_page_size": 8192}}' >"$tmp/huge.json"
expect 1 "bake.texel_size=0.2 gives about .* lightmap texels .* over this server.s limit .*--max-texels" -- \
  "$bin/rad" submit "$scene" --spec "$tmp/huge.json" --server "$addr"
check "the server keeps serving" "$bin/rad" list --server "$addr"
check "nothing was queued" bash -c "! '$bin/rad' list --server '$addr' | grep -q job-"
check "the server is alive" kill -0 "$server_pid"
kill "$server_pid"
wait "$server_pid" 2>/dev/null
# The estimate (surface area / texel area) passes, the atlas's exact count (charts with their
# padding) does not: the job fails in the planner with the count, and nothing crashes.
start_server "$tmp/d1" --max-texels 36000
printf '{"bake": {"texel_size": 7.5}}' >"$tmp/demo.json"
j=$("$bin/rad" submit "$scene" --spec "$tmp/demo.json" --server "$addr" 2>/dev/null | tail -1)
expect 1 "the lightmap needs about .* texels at bake.texel_size=7.5, over the limit of 36000" -- \
  "$bin/rad" watch "$j" --server "$addr"
check "the server is alive" kill -0 "$server_pid"
kill "$server_pid"
wait "$server_pid" 2>/dev/null

# --- A job the server keeps dying in fails after --max-plan-starts ---
# No workers: the planner builds the atlas and waits for its first gather tasks.
printf '{"bake": {"texel_size": 10, "max_passes": 10000, "tolerance": 0}}' >"$tmp/long.json"
: >"$tmp/server.log"
start_server "$tmp/d2" --max-plan-starts 2
job=$("$bin/rad" submit "$scene" --spec "$tmp/long.json" --server "$addr" 2>/dev/null | tail -1)
for n in 1 2; do
  wait_log "event=plan_start job=$job start=$n" && echo "ok: planner start $n"
  kill -9 "$server_pid"
  wait "$server_pid" 2>/dev/null
  start_server "$tmp/d2" --max-plan-starts 2
done
expect 1 "stopped without warning 2 times while planning this job" -- \
  "$bin/rad" watch "$job" --server "$addr"
check "no third planner start" bash -c "! grep -q 'event=plan_start job=$job start=3' '$tmp/server.log'"
# A graceful stop is not a crash: the next start is number 1 again.
job2=$("$bin/rad" submit "$scene" --spec "$tmp/long.json" --server "$addr" 2>/dev/null | tail -1)
wait_log "event=plan_start job=$job2 start=1" && echo "ok: second job planned"
kill -TERM "$server_pid"
wait "$server_pid" 2>/dev/null
: >"$tmp/server.log"
start_server "$tmp/d2" --max-plan-starts 2
wait_log "event=plan_start job=$job2 start=1" && echo "ok: after SIGTERM the job starts as start 1 again"
"$bin/rad" cancel "$job2" --server "$addr" >/dev/null 2>&1
kill "$server_pid"
wait "$server_pid" 2>/dev/null

[ $fail = 0 ] && echo "all hardening tests passed"
exit $fail
