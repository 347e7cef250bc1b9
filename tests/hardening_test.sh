#!/usr/bin/env bash
# Hardening of rad-server against jobs that would take it down, with real processes on
# loopback (issue 15, docs/service.md "Limits"):
# - under a 4 GiB address-space limit (the Kubernetes base's memory limit), a Cornell box with
#   0.2 mm texels and 8192² pages (~50 M texels) is refused at submit with an error naming
#   bake.texel_size, and the server keeps serving (it used to be accepted, abort in the
#   planner with std::bad_alloc, and abort again at every restart);
# - a job whose planning the server dies in (SIGKILL) fails after --max-plan-starts starts
#   instead of looping; a graceful restart (SIGTERM) gives its start back;
# - textures: a 16384² PNG (~1 MB, 3 GiB once decoded) is refused at submit from its header
#   under the same 4 GiB limit, and so is an image in another format named .png;
# - workers (rad-test-worker speaks WorkerService directly): another build is refused at
#   Connect, a wrong session secret cannot lease, a worker that heartbeats but never finishes
#   loses its task at --task-deadline-seconds, and a bake pinned to a renderer no connected
#   baker has fails after --unserved-job-seconds;
# - tokens never cross a network in plaintext: the server, rad and the workers refuse a
#   non-loopback address with a token but no TLS, unless --insecure.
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

# --- Texture bombs: refused at submit from the header, the server untouched ---
textured() {  # textured DIR IMAGE: a lit quad whose material's map_Kd is IMAGE
  mkdir -p "$1"
  printf 'newmtl t\nKd 1 1 1\nmap_Kd %s\nnewmtl l\nKd 0 0 0\nKe 5 5 5\n' "$2" >"$1/t.mtl"
  printf 'mtllib t.mtl\nv 0 0 0\nv 1 0 0\nv 1 0 1\nv 0 0 1\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl t\nf 1/1 3/3 2/2\nf 1/1 4/4 3/3\nusemtl l\nv 0.4 1 0.4\nv 0.6 1 0.4\nv 0.6 1 0.6\nf 5 6 7\n' >"$1/t.obj"
}
textured "$tmp/bomb" big.png
oiiotool --create 16384x16384 1 -d uint8 -o "$tmp/bomb/big.png"
echo "ok: a 16384x16384 PNG of $(stat -c %s "$tmp/bomb/big.png") bytes"
textured "$tmp/tga" image.png
oiiotool --create 8x8 3 -d uint8 -o "$tmp/tga/image.tga" && mv "$tmp/tga/image.tga" "$tmp/tga/image.png"
start_server "$tmp/d3"
printf '{"bake": {"texel_size": 0.1}}' >"$tmp/coarse.json"
expect 1 "16384x16384 is over the limit of 67108864 texels" -- \
  "$bin/rad" submit "$tmp/bomb/t.obj" --spec "$tmp/coarse.json" --server "$addr"
expect 1 "not a PNG, JPEG, OpenEXR or Radiance HDR image" -- \
  "$bin/rad" submit "$tmp/tga/t.obj" --spec "$tmp/coarse.json" --server "$addr"
check "the server is alive" kill -0 "$server_pid"
kill "$server_pid"
wait "$server_pid" 2>/dev/null

# --- Workers that cannot be trusted ---
probe() { "$bin/rad-test-worker" --server "$addr" "$@"; }
start_server "$tmp/d4" --task-deadline-seconds 3 --lease-seconds 2 --max-attempts 1 \
  --unserved-job-seconds 2
check "another build is refused at Connect (FAILED_PRECONDITION)" \
  bash -c "'$bin/rad-test-worker' --server '$addr' --version '0.0.1 000000000000' --max-tasks 0 | grep -q 'connect code=9 .*0.0.1 000000000000'"
check "a wrong session secret cannot lease (PERMISSION_DENIED)" \
  bash -c "'$bin/rad-test-worker' --server '$addr' --session 00000000000000000000000000000000 | grep -q 'lease code=7'"
# A worker that leases a gather task and heartbeats every 0.5 s, never finishing it.
job=$("$bin/rad" submit "$scene" --spec "$tmp/long.json" --server "$addr" 2>/dev/null | tail -1)
probe --renderer "hung renderer" --max-tasks 1 --hold 7 --heartbeat-seconds 0.5 >"$tmp/hung.out"
check "the hung worker held its task, heartbeating" grep -q "heartbeat code=0 ok=1 leased=1" "$tmp/hung.out"
check "its heartbeats stopped renewing it after the deadline" grep -q "heartbeat code=0 ok=1 leased=0" "$tmp/hung.out"
expect 1 "task 0 failed 1 times; last: baker-[0-9a-f-]*: ran past the task deadline of 3 s" -- \
  "$bin/rad" watch "$job" --server "$addr"
kill "$server_pid"
wait "$server_pid" 2>/dev/null
# A bake pinned to a renderer whose only baker left: it fails instead of waiting for ever.
start_server "$tmp/d5" --unserved-job-seconds 2
job=$("$bin/rad" submit "$scene" --spec "$tmp/long.json" --server "$addr" 2>/dev/null | tail -1)
probe --renderer "ghost renderer" --max-tasks 1 >"$tmp/ghost.out"
check "the ghost baker leased a task" grep -q "lease code=0 ok=1 tasks=1" "$tmp/ghost.out"
expect 1 "no connected baker has the GL renderer .ghost renderer. this job's bake is pinned to" -- \
  "$bin/rad" watch "$job" --server "$addr"
check "the server is alive" kill -0 "$server_pid"
kill "$server_pid"
wait "$server_pid" 2>/dev/null

# --- Tokens never cross a network in plaintext without --insecure ---
head -c 24 /dev/urandom | od -An -tx1 | tr -d ' \n' >"$tmp/c.token"
head -c 24 /dev/urandom | od -An -tx1 | tr -d ' \n' >"$tmp/w.token"
expect 1 "0.0.0.0:0 is not a loopback address or Unix socket: the token would cross the network in plaintext; give --tls-cert/--tls-key (TLS), or --insecure" -- \
  "$bin/rad-server" --listen 0.0.0.0:0 --data "$tmp/d6" --client-token-file "$tmp/c.token" \
  --worker-token-file "$tmp/w.token"
# (rad: exit 2, its code for connection options that cannot work.)
expect 2 "192.0.2.1:7000 is not a loopback address .* give --tls-ca (TLS), or --insecure" -- \
  "$bin/rad" list --server 192.0.2.1:7000 --token-file "$tmp/c.token"
expect 1 "192.0.2.1:7000 is not a loopback address .* give --tls-ca (TLS), or --insecure" -- \
  "$bin/rad-tracer" serve --server 192.0.2.1:7000 --token-file "$tmp/w.token"
# With --insecure the server starts (and a loopback client needs no flag).
rm -f "$tmp/ready"
"$bin/rad-server" --listen 0.0.0.0:0 --data "$tmp/d6" --client-token-file "$tmp/c.token" \
  --worker-token-file "$tmp/w.token" --insecure --ready-file "$tmp/ready" >>"$tmp/server.log" 2>&1 &
server_pid=$!
pids+=("$server_pid")
for _ in $(seq 1 200); do [ -s "$tmp/ready" ] && break; sleep 0.05; done
check "with --insecure the server serves; a loopback client sends its token without TLS" \
  "$bin/rad" list --server "127.0.0.1:$(sed 's/.*://' "$tmp/ready")" --token-file "$tmp/c.token"
kill "$server_pid"
wait "$server_pid" 2>/dev/null

[ $fail = 0 ] && echo "all hardening tests passed"
exit $fail
