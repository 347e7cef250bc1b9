#!/usr/bin/env bash
# The render service end to end, with real processes on loopback (rad-server, rad-baker serve,
# rad-tracer serve, rad): the service's image is bit-identical to a local bake + render and
# with 1 or 3 workers; a worker killed with SIGKILL mid-bake and the server killed with
# SIGKILL mid-job and restarted change nothing; cancel; two concurrent jobs; the bake cache;
# a relight (the same scene with another light colour reuses the bakers' transport rows and
# equals a local bake of the edited scene); a sky map uploaded with the scene (service ==
# local); a graceful server restart costs no attempt; bad input (a missing or corrupt sky map
# too) rejected at submit while the server keeps serving; tokens; TLS (an unreadable --tls-ca is an error); one server per data directory.
# Usage: service_test.sh BUILD_BIN_DIR SOURCE_DIR
set -u
bin="$1"
src="$2"
. "$(dirname "$0")/cli_lib.sh"
scratch
scene="$src/scenes/cornell_box/cornell_box.obj"
# Small and quick (about 10 s of llvmpipe work per bake). batch_size does not change results,
# so specs that differ only in it have other bake keys (no cache hit) and the same image.
spec() {  # spec NAME BATCH [extra JSON members]
  printf '{"bake": {"texel_size": 20, "hemicube_resolution": 32, "batch_size": %s}, "image": {"width": 64, "height": 64, "samples_per_pixel": 4}, "probes": [{"position": [278, 450, 559.2], "normal": [0, 0, -1]}]%s}' \
    "$2" "${3:-}" > "$tmp/$1.json"
}
spec s1 144
spec s2 64
spec s3 32
spec s4 16
spec s5 8
spec s6 24
# The id a worker's log names for its session with the server.
worker_id() { grep -o 'event=connected server=[^ ]* worker=[^ ]*' "$1" | tail -1 | sed 's/.*worker=//'; }
# stop_while_leased PID ID [TRIES]: SIGSTOP the worker and return 0 (leaving it stopped) once the
# server lists a lease for it; otherwise let it go on and try again, 1 after TRIES (200).
stop_while_leased() {
  for _ in $(seq 1 "${3:-200}"); do
    kill -STOP "$1"
    "$bin/rad" workers --server "$addr" --json 2>/dev/null | python3 -c "import json,sys; sys.exit(0 if any(w['id'] == sys.argv[1] and int(w.get('leased_tasks', 0)) > 0 for w in map(json.loads, sys.stdin)) else 1)" "$2" && return 0
    kill -CONT "$1"
    sleep 0.05
  done
  return 1
}
# A job that runs for minutes (cancelled long before it ends).
printf '{"bake": {"texel_size": 10, "max_passes": 10000, "tolerance": 0}}' > "$tmp/long.json"

same_image() {  # same_image A.exr B.exr: every pixel bit-identical
  idiff -fail 0 -warn 0 "$1" "$2" >/dev/null
}

start_server() {  # start_server DATA LISTEN [extra args]: sets server_pid, addr
  local data="$1" listen="$2"
  shift 2
  rm -f "$tmp/ready"
  "$bin/rad-server" --listen "$listen" --data "$data" --ready-file "$tmp/ready" "$@" \
    >>"$tmp/server.log" 2>&1 &
  server_pid=$!
  pids+=("$server_pid")
  for _ in $(seq 1 200); do [ -s "$tmp/ready" ] && break; sleep 0.05; done
  addr=$(cat "$tmp/ready")
}
start_workers() {  # start_workers N TAG: N bakers and N tracers
  for i in $(seq 1 "$1"); do
    "$bin/rad-baker" serve --server "$addr" --cache-dir "$tmp/cache/b$2-$i" >"$tmp/baker-$2-$i.log" 2>&1 &
    pids+=($!)
    "$bin/rad-tracer" serve --server "$addr" --cache-dir "$tmp/cache/t$2-$i" --parallel 1 >"$tmp/tracer-$2-$i.log" 2>&1 &
    pids+=($!)
  done
}
run_job() {  # run_job SPEC OUT [SCENE]: submit, watch, fetch; echoes the job id
  local id
  id=$("$bin/rad" submit "${3:-$scene}" --spec "$tmp/$1.json" --server "$addr" 2>"$tmp/submit.err" | tail -1)
  "$bin/rad" watch "$id" --server "$addr" >/dev/null 2>"$tmp/watch.err" || { echo "watch failed: $(tail -2 "$tmp/watch.err")" >&2; }
  "$bin/rad" fetch "$id" --server "$addr" --out "$tmp/$2" 2>"$tmp/fetch.err"
  echo "$id"
}

# --- Reference: the local bake + render of the same spec.
"$bin/rad-baker" bake "$scene" --spec "$tmp/s1.json" --out "$tmp/local" >/dev/null 2>&1
# (rad-tracer takes the spec without its bake-stage parts: the bake is done.)
printf '{"image": {"width": 64, "height": 64, "samples_per_pixel": 4}}' > "$tmp/trace_only.json"
"$bin/rad-tracer" render --baked "$tmp/local" --spec "$tmp/trace_only.json" --out "$tmp/local/render" >/dev/null 2>&1

# --- One server, one worker of each kind.
start_server "$tmp/data" 127.0.0.1:0 --metrics 127.0.0.1:0
port=${addr##*:}
start_workers 1 a
id1=$(run_job s1 j1)
check "1 worker: job succeeded with every output" test -s "$tmp/j1/image.exr" -a -s "$tmp/j1/image.png" -a -s "$tmp/j1/report.json" -a -s "$tmp/j1/lightmaps/page_000.exr"
check "service image == local bake + render, bit for bit" same_image "$tmp/local/render/image.exr" "$tmp/j1/image.exr"
check "service lightmap == local lightmap, bit for bit" same_image "$tmp/local/lightmaps/page_000.exr" "$tmp/j1/lightmaps/page_000.exr"
check "report names the GL renderer" grep -q '"gl_renderer": "llvmpipe' "$tmp/j1/report.json"
check "transport counted over the bakers: 1 worker keeps the rows the local bake keeps" python3 -c "import json,sys; a=json.load(open(sys.argv[1]))['transport']; b=json.load(open(sys.argv[2]))['transport']; k=('rows_kept','rows_not_kept','rows_applied','bytes'); sys.exit(0 if b['counted'] and b['rows_kept'] > 0 and b['rows_applied'] > 0 and all(a[x] == b[x] for x in k) else 1)" "$tmp/local/report.json" "$tmp/j1/report.json"
check "probes in the service report == local probes" python3 -c "import json,sys; a=json.load(open(sys.argv[1]))['probes']; b=json.load(open(sys.argv[2]))['probes']; sys.exit(0 if a == b and 'radiance' in a[0] else 1)" "$tmp/local/report.json" "$tmp/j1/report.json"

# --- Cache: the same scene and bake settings again.
id2=$(run_job s1 j2)
check "cache hit: report says so" grep -q '"bake_cached": true' "$tmp/j2/report.json"
check "cache hit: same image" same_image "$tmp/j1/image.exr" "$tmp/j2/image.exr"
check "cache hit: no gather tasks" bash -c "! grep -q 'job=$id2 pass=' '$tmp/server.log'"

# --- Three workers of each kind.
# The baker above holds the transport rows of jobs 1 and 2, and a job that differs only in
# batch_size has their transport key: it would relight on that one baker. It leaves, so the
# next job is baked by three bakers that hold nothing.
a_baker=$(pgrep -f "rad-baker serve --server $addr --cache-dir $tmp/cache/ba-1")
kill -TERM "$a_baker"
wait "$a_baker" 2>/dev/null
start_workers 2 b
"$bin/rad-baker" serve --server "$addr" --cache-dir "$tmp/cache/bb-3" >"$tmp/baker-b-3.log" 2>&1 &
pids+=($!)
for _ in $(seq 1 200); do [ "$("$bin/rad" workers --server "$addr" | wc -l)" = 6 ] && break; sleep 0.1; done
check "rad workers lists 6" test "$("$bin/rad" workers --server "$addr" | wc -l)" = 6
run_job s2 j3 >/dev/null
check "3 workers: baked, not a cache hit" grep -q '"bake_cached": false' "$tmp/j3/report.json"
check "3 workers: more than one baker and one tracer did tasks" python3 -c "import json,sys; w=json.load(open(sys.argv[1]))['service']['workers']; sys.exit(0 if len(w.get('gather', {})) > 1 and len(w.get('trace_tile', {})) > 1 else 1)" "$tmp/j3/report.json"
check "3 workers: same image as 1 worker" same_image "$tmp/j1/image.exr" "$tmp/j3/image.exr"
check "3 workers: same lightmap" same_image "$tmp/j1/lightmaps/page_000.exr" "$tmp/j3/lightmaps/page_000.exr"
rendered() { python3 -c "import json,sys; print(sum(p['hemicubes_rendered'] for p in json.load(open(sys.argv[1]))['passes']))" "$1"; }
r1=$(rendered "$tmp/j1/report.json"); r3=$(rendered "$tmp/j3/report.json")
echo "hemicubes rendered: 1 worker $r1, 3 workers $r3"
# Affinity: later passes of a texel go to the baker holding its row (without it, 2.8x).
check "3 workers: at most 1.5x the hemicubes of 1 worker (affinity)" test "$((2 * r3))" -le "$((3 * r1))"

# --- A baker killed with SIGKILL mid-bake.
id4=$("$bin/rad" submit "$scene" --spec "$tmp/s3.json" --server "$addr" 2>/dev/null | tail -1)
for _ in $(seq 1 400); do grep -q "job=$id4 pass=2" "$tmp/server.log" && break; sleep 0.05; done
victim=$(pgrep -f "rad-baker serve --server $addr --cache-dir $tmp/cache/bb-1")
vid=$(worker_id "$tmp/baker-b-1.log")
# Killed while it holds a lease of the job if it can be caught so (the passes after the first
# are short; the lease's release is asserted on a long job below, where there is time).
stop_while_leased "$victim" "$vid"
kill -9 "$victim"
wait "$victim" 2>/dev/null
"$bin/rad" watch "$id4" --server "$addr" >/dev/null 2>&1
check "baker SIGKILLed mid-bake: job succeeded" test $? = 0
"$bin/rad" fetch "$id4" --server "$addr" --out "$tmp/j4" 2>/dev/null
check "baker SIGKILLed mid-bake: same image" same_image "$tmp/j1/image.exr" "$tmp/j4/image.exr"

# --- The server killed with SIGKILL mid-job, restarted on the same data directory and port.
id5=$("$bin/rad" submit "$scene" --spec "$tmp/s4.json" --server "$addr" 2>/dev/null | tail -1)
"$bin/rad" watch "$id5" --server "$addr" >/dev/null 2>"$tmp/watch5.err" &
watcher=$!
for _ in $(seq 1 400); do grep -q "job=$id5 pass=3" "$tmp/server.log" && break; sleep 0.05; done
kill -9 "$server_pid"
wait "$server_pid" 2>/dev/null
sleep 1
start_server "$tmp/data" "127.0.0.1:$port" --metrics 127.0.0.1:0
wait "$watcher"
check "server SIGKILLed mid-job: rad watch rejoined and the job succeeded" test $? = 0
check "the restarted server resumed the job" grep -q "event=resume job=$id5" "$tmp/server.log"
"$bin/rad" fetch "$id5" --server "$addr" --out "$tmp/j5" 2>/dev/null
check "server SIGKILLed mid-job: same image" same_image "$tmp/j1/image.exr" "$tmp/j5/image.exr"
check "earlier jobs survived the restart" "$bin/rad" fetch "$id1" --server "$addr" --out "$tmp/j1b"

# --- Two jobs at once.
ida=$("$bin/rad" submit "$scene" --spec "$tmp/s5.json" --server "$addr" 2>/dev/null | tail -1)
idb=$("$bin/rad" submit "$scene" --spec "$tmp/s6.json" --server "$addr" 2>/dev/null | tail -1)
"$bin/rad" watch "$ida" --server "$addr" >/dev/null 2>&1; ra=$?
"$bin/rad" watch "$idb" --server "$addr" >/dev/null 2>&1; rb=$?
check "two concurrent jobs both succeeded" test "$ra$rb" = 00
"$bin/rad" fetch "$ida" --server "$addr" --out "$tmp/ja" 2>/dev/null
"$bin/rad" fetch "$idb" --server "$addr" --out "$tmp/jb" 2>/dev/null
check "concurrent jobs: both images right" bash -c "idiff -fail 0 -warn 0 '$tmp/j1/image.exr' '$tmp/ja/image.exr' >/dev/null && idiff -fail 0 -warn 0 '$tmp/j1/image.exr' '$tmp/jb/image.exr' >/dev/null"

# --- Relight: the same geometry with another light colour. The bakers still hold the rows of
# the jobs above (same transport key): they apply them with the new Ke instead of rendering.
mkdir -p "$tmp/relit"
cp "$scene" "$tmp/relit/"
sed 's/^Ke 17 12 4$/Ke 6 12 17/' "$src/scenes/cornell_box/cornell_box.mtl" > "$tmp/relit/cornell_box.mtl"
"$bin/rad-baker" bake "$tmp/relit/cornell_box.obj" --spec "$tmp/s1.json" --out "$tmp/local_relit" >/dev/null 2>&1
idr=$(run_job s1 jr "$tmp/relit/cornell_box.obj")
rr=$(rendered "$tmp/jr/report.json")
echo "relight: $rr hemicubes rendered (the first bake: $r1)"
check "relight: the report names the job whose rows were reused" python3 -c "import json,sys; t=json.load(open(sys.argv[1]))['transport']; sys.exit(0 if t['reused_from'] in sys.argv[2:] else 1)" "$tmp/jr/report.json" "$ida" "$idb"
check "relight: said in the skip decisions" grep -q 'transport reused from job' "$tmp/jr/report.json"
check "relight: under 1% of the hemicubes of a bake" test "$((100 * rr))" -le "$r1"
check "relight: lightmap == local bake of the edited scene, bit for bit" same_image "$tmp/local_relit/lightmaps/page_000.exr" "$tmp/jr/lightmaps/page_000.exr"
check "relight: the light colour shows" bash -c "! same_image '$tmp/j1/lightmaps/page_000.exr' '$tmp/jr/lightmaps/page_000.exr'"

# --- SIGTERM to a worker: it stops leasing, closes its session, exits 0.
term=$(pgrep -f "rad-tracer serve --server $addr --cache-dir $tmp/cache/tb-2")
kill -TERM "$term"
for _ in $(seq 1 100); do kill -0 "$term" 2>/dev/null || break; sleep 0.05; done
wait "$term"
check "a tracer exits 0 on SIGTERM" test $? = 0
check "its session ended cleanly" grep -q "event=stopped" "$tmp/tracer-b-2.log"

# --- A baker SIGKILLed while it holds a lease (stopped first, so it can finish nothing): the
# server releases the lease when the session ends. On the long job, which has tasks for minutes.
idc=$("$bin/rad" submit "$scene" --spec "$tmp/long.json" --server "$addr" 2>/dev/null | tail -1)
victim=$(pgrep -f "rad-baker serve --server $addr --cache-dir $tmp/cache/bb-2")
vid=$(worker_id "$tmp/baker-b-2.log")
check "a baker was caught holding a lease of the long job" stop_while_leased "$victim" "$vid" 600
kill -9 "$victim"
wait "$victim" 2>/dev/null
for _ in $(seq 1 200); do grep -q "event=worker_disconnected worker=$vid " "$tmp/server.log" && break; sleep 0.05; done
check "the killed baker's lease was released when its session ended" \
  grep -q "event=worker_disconnected worker=$vid released=[1-9]" "$tmp/server.log"

# --- Cancel (the same long job).
check "rad cancel" "$bin/rad" cancel "$idc" --server "$addr"
"$bin/rad" watch "$idc" --server "$addr" >/dev/null 2>&1
check "a cancelled job's watch exits 3" test $? = 3
expect 1 "already ended" -- "$bin/rad" cancel "$idc" --server "$addr"
expect 1 "FAILED_PRECONDITION\|only a succeeded job" -- "$bin/rad" fetch "$idc" --server "$addr" --out "$tmp/jc"

# --- A sky map travels with the scene (rad submit uploads it) and lights the box through its
# opening; the service's lightmap equals a local bake's, bit for bit.
mkdir -p "$tmp/sky"
cp "$src/scenes/cornell_box/cornell_box.obj" "$src/scenes/cornell_box/cornell_box.mtl" "$tmp/sky/"
oiiotool --pattern constant:color=0.5,0.7,1.0 16x8 3 -d float -o "$tmp/sky/sky.exr"
printf '{"bake": {"texel_size": 40, "hemicube_resolution": 16}, "image": {"width": 32, "height": 32, "samples_per_pixel": 1}, "environment": {"map": "sky.exr", "scale": 2}}' > "$tmp/sky.json"
"$bin/rad-baker" bake "$tmp/sky/cornell_box.obj" --spec "$tmp/sky.json" --out "$tmp/sky_local" >/dev/null 2>&1
run_job sky jsky "$tmp/sky/cornell_box.obj" >/dev/null
check "sky map: uploaded with the scene, service lightmap == local, bit for bit" same_image "$tmp/sky_local/lightmaps/page_000.exr" "$tmp/jsky/lightmaps/page_000.exr"
check "sky map: named in the report's settings" grep -q '"map": "sky.exr"' "$tmp/jsky/report.json"

# --- Bad input at submit: a clear error, nothing queued, the server keeps serving.
printf 'newmtl w\nKd 0.5 0.5 0.5\nnewmtl l\nKd 0 0 0\nKe 1 1 1\n' > "$tmp/m.mtl"
printf 'mtllib m.mtl\nusemtl w\nv 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n' > "$tmp/nan.obj"
printf 'mtllib m.mtl\nusemtl w\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n' > "$tmp/idx.obj"
printf 'mtllib missing.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n' > "$tmp/nomtl.obj"
mkdir -p "$tmp/sub"
printf 'mtllib ../m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n' > "$tmp/sub/escape.obj"
printf '{"bake": {"texel_sise": 1}}' > "$tmp/unknown.json"
printf '{"bake": {"texel_size": -1}}' > "$tmp/negative.json"
before=$("$bin/rad" list --server "$addr" | wc -l)
expect 1 "nan.obj:4:" -- "$bin/rad" submit "$tmp/nan.obj" --server "$addr"
expect 1 "out of range" -- "$bin/rad" submit "$tmp/idx.obj" --server "$addr"
expect 1 "missing.mtl: no such file" -- "$bin/rad" submit "$tmp/nomtl.obj" --server "$addr"
expect 1 "outside the scene's directory" -- "$bin/rad" submit "$tmp/sub/escape.obj" --server "$addr"
expect 1 "no such file" -- "$bin/rad" submit "$tmp/absent.obj" --server "$addr"
expect 1 "texel_sise" -- "$bin/rad" submit "$scene" --spec "$tmp/unknown.json" --server "$addr"
expect 1 "bake.texel_size=-1" -- "$bin/rad" submit "$scene" --spec "$tmp/negative.json" --server "$addr"
printf '{"environment": {"map": "absent.exr"}}' > "$tmp/nosky.json"
printf 'not an image' > "$tmp/sky/corrupt.exr"
printf '{"environment": {"map": "corrupt.exr"}}' > "$tmp/badsky.json"
expect 1 "environment.map 'absent.exr': no such file" -- "$bin/rad" submit "$tmp/sky/cornell_box.obj" --spec "$tmp/nosky.json" --server "$addr"
expect 1 "environment.map 'corrupt.exr'" -- "$bin/rad" submit "$tmp/sky/cornell_box.obj" --spec "$tmp/badsky.json" --server "$addr"
expect 2 "not in range" -- "$bin/rad" submit "$scene" --priority 5000 --server "$addr"
expect 2 "does not exist" -- "$bin/rad" watch job-999-000000 --server "$addr"
check "nothing was queued by bad input" test "$("$bin/rad" list --server "$addr" | wc -l)" = "$before"
expect 2 "unreachable\|failed to connect\|Connection refused\|UNAVAILABLE\|connect" -- "$bin/rad" list --server 127.0.0.1:1
metrics=$(metrics_address "$tmp/server.log")
curl -s "http://$metrics/metrics" > "$tmp/metrics.txt"
check "metrics: hemicubes and rays counted, workers by kind" bash -c "grep -q '^rad_hemicubes_gathered_total [1-9]' '$tmp/metrics.txt' && grep -q '^rad_rays_traced_total [1-9]' '$tmp/metrics.txt' && grep -q '^rad_workers{kind=\"baker\"} [1-9]' '$tmp/metrics.txt' && grep -q '^rad_job_duration_seconds_count{state=\"succeeded\"} [1-9]' '$tmp/metrics.txt'"
kill "$server_pid"
wait "$server_pid" 2>/dev/null
check "rad-server exits 0 on SIGTERM" test $? = 0

# --- A worker stopped while a task outlives its --drain-seconds: it hands the task back (no
# attempt used), exits 0 at once, and the task is queued again.
start_server "$tmp/d4" 127.0.0.1:0 --metrics 127.0.0.1:0
metrics=$(metrics_address "$tmp/server.log")
"$bin/rad-baker" serve --server "$addr" --cache-dir "$tmp/cache/drain" --drain-seconds 0.3 >"$tmp/drain.log" 2>&1 &
drainer=$!
pids+=("$drainer")
# Hemicubes of 512^2: one 256-point gather task takes seconds on llvmpipe.
printf '{"bake": {"texel_size": 20, "hemicube_resolution": 512}}' > "$tmp/slow.json"
ids=$("$bin/rad" submit "$scene" --spec "$tmp/slow.json" --server "$addr" 2>/dev/null | tail -1)
for _ in $(seq 1 600); do
  curl -s "http://$metrics/metrics" | grep -q '^rad_tasks{kind="gather",state="leased"} 1$' && break
  sleep 0.05
done
t_term=$(date +%s.%N)
kill -TERM "$drainer"
wait "$drainer"
rc=$?
t_exit=$(date +%s.%N)
check "a baker stopped mid-task exits 0" test "$rc" = 0
check "... within its drain time (+1 s), not after the task" python3 -c "import sys; sys.exit(0 if $t_exit - $t_term < 1.3 else 1)"
check "... handing the task back" grep -q "event=handed_back job=$ids task=[0-9]* ok=true" "$tmp/drain.log"
curl -s "http://$metrics/metrics" > "$tmp/metrics2.txt"
check "the server re-queued it without using an attempt" bash -c "grep -q 'job=$ids .*handed_back=true.*now=queued' '$tmp/server.log' && grep -q '^rad_tasks_handed_back_total 1$' '$tmp/metrics2.txt' && grep -q '^rad_tasks_failed_total 0$' '$tmp/metrics2.txt'"
"$bin/rad" cancel "$ids" --server "$addr" >/dev/null 2>&1
kill "$server_pid"
wait "$server_pid" 2>/dev/null

# --- A graceful restart costs no task an attempt: with --max-attempts 1, SIGTERM to the server
# while a baker holds a gather task, and a restart on the same data directory and port: the
# task was given back uncounted and the job succeeds.
printf '{"bake": {"texel_size": 20, "hemicube_resolution": 128}, "image": {"width": 32, "height": 32, "samples_per_pixel": 1}}' > "$tmp/graceful.json"
start_server "$tmp/d5" 127.0.0.1:0 --max-attempts 1 --shutdown-grace-seconds 0.2 --metrics 127.0.0.1:0
port5=${addr##*:}
metrics=$(metrics_address "$tmp/server.log")
start_workers 1 g
idg=$("$bin/rad" submit "$scene" --spec "$tmp/graceful.json" --server "$addr" 2>/dev/null | tail -1)
for _ in $(seq 1 600); do
  curl -s "http://$metrics/metrics" | grep -q '^rad_tasks{kind="gather",state="leased"} 1$' && break
  sleep 0.05
done
kill -TERM "$server_pid"
wait "$server_pid"
check "SIGTERM with a task leased: rad-server exits 0" test $? = 0
check "... the baker's session gave its task back without using the attempt" grep -Eq "event=worker_disconnected .*released=1 server_stopping=true" "$tmp/server.log"
start_server "$tmp/d5" "127.0.0.1:$port5" --max-attempts 1
"$bin/rad" watch "$idg" --server "$addr" >/dev/null 2>"$tmp/watchg.err"
check "after the graceful restart the job succeeds (max-attempts 1)" test $? = 0
kill "$server_pid"
wait "$server_pid" 2>/dev/null

# --- Tokens and TLS.
printf 'client-token-0123456789\n' > "$tmp/client.token"
printf 'worker-token-0123456789\n' > "$tmp/worker.token"
expect 1 "not a loopback address" -- "$bin/rad-server" --listen 0.0.0.0:0 --data "$tmp/d2"
start_server "$tmp/d3" 127.0.0.1:0 --client-token-file "$tmp/client.token" --worker-token-file "$tmp/worker.token"
expect 1 "needs a token" -- "$bin/rad" list --server "$addr"
expect 1 "not a valid client token" -- "$bin/rad" list --server "$addr" --token-file "$tmp/worker.token"
check "the client token is accepted" "$bin/rad" list --server "$addr" --token-file "$tmp/client.token"
"$bin/rad-tracer" serve --server "$addr" --cache-dir "$tmp/cache/tok" --token-file "$tmp/client.token" >"$tmp/badworker.log" 2>&1 &
bw=$!
pids+=("$bw")
sleep 1
check "a worker with a client token is refused" grep -q "not a valid worker token" "$tmp/badworker.log"
kill "$bw" "$server_pid"
wait "$bw" "$server_pid" 2>/dev/null
openssl req -x509 -newkey rsa:2048 -nodes -keyout "$tmp/key.pem" -out "$tmp/cert.pem" -days 2 \
  -subj "/CN=localhost" -addext "subjectAltName=DNS:localhost" >/dev/null 2>&1
start_server "$tmp/d4" 127.0.0.1:0 --tls-cert "$tmp/cert.pem" --tls-key "$tmp/key.pem"
check "TLS: a client that verifies the certificate connects" "$bin/rad" list --server "localhost:${addr##*:}" --tls-ca "$tmp/cert.pem"
expect 2 "tls-ca .*missing.pem: cannot read" -- "$bin/rad" list --server "localhost:${addr##*:}" --tls-ca "$tmp/missing.pem"
expect 2 "no PEM certificate" -- "$bin/rad" list --server "localhost:${addr##*:}" --tls-ca "$tmp/client.token"
expect 1 "tls-ca .*missing.pem: cannot read" -- "$bin/rad-tracer" serve --server "localhost:${addr##*:}" --tls-ca "$tmp/missing.pem"
expect 1 "in use by another rad-server" -- "$bin/rad-server" --listen 127.0.0.1:0 --data "$tmp/d4"
expect 2 "" -- "$bin/rad" list --server "$addr"
kill "$server_pid"

[ $fail = 0 ] && echo "all service tests passed"
exit $fail
