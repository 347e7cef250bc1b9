#!/usr/bin/env bash
# Chaos (issue 15; docs/service.md "Determinism, retries, resume"): 12 small jobs on 4 bakers
# and 2 tracers, submitted one every 2.5 s (so that the run outlasts the schedule of kills
# however fast the bakes get), while, every 2-3 s, a random worker is SIGKILLed or SIGTERMed
# and restarted, and the server is SIGKILLed twice and SIGTERMed once (each time restarted on
# the same data directory and port); then the kills stop and the farm finishes. Every job must
# end succeeded with outputs bit-identical to a clean run of the same spec (one baker, one
# tracer, nothing killed), no task may use up its attempts, and the server's peak RSS (sampled
# every 0.5 s, over all its lives) must stay under 1 GiB; the test prints the kills and the
# figure.
# Usage: chaos_test.sh BUILD_BIN_DIR SOURCE_DIR
set -u
bin="$1"
src="$2"
. "$(dirname "$0")/cli_lib.sh"
scratch
scene="$src/scenes/cornell_box/cornell_box.obj"
jobs=12
# Small bakes (a few seconds of llvmpipe each); batch_size does not change results but gives
# each job its own bake key (no cache hits), the seed its own image.
for i in $(seq 1 $jobs); do
  printf '{"bake": {"texel_size": 40, "hemicube_resolution": 32, "batch_size": %d}, "image": {"width": 48, "height": 48, "samples_per_pixel": 4}, "seed": %d}' \
    $((8 + 8 * i)) "$i" >"$tmp/spec$i.json"
done

server_pid=""
start_server() {  # start_server DATA LISTEN: sets server_pid, addr
  rm -f "$tmp/ready"
  "$bin/rad-server" --listen "$2" --data "$1" --ready-file "$tmp/ready" --lease-seconds 4 \
    >>"$tmp/server.log" 2>&1 &
  server_pid=$!
  pids+=("$server_pid")
  for _ in $(seq 1 400); do [ -s "$tmp/ready" ] && break; sleep 0.05; done
  addr=$(cat "$tmp/ready")
}
declare -a worker_pid worker_cmd
start_worker() {  # start_worker SLOT: (re)starts the worker of that slot
  local slot="$1"
  ${worker_cmd[$slot]} >>"$tmp/worker-$slot.log" 2>&1 &
  worker_pid[$slot]=$!
  pids+=($!)
}
submit_one() {  # submit_one TAG I: submits spec I, appends its id to $tmp/TAG.ids; fails if not
  local id
  id=$("$bin/rad" submit "$scene" --spec "$tmp/spec$2.json" --server "$addr" 2>>"$tmp/submit.err" |
    tail -1)
  [ -n "$id" ] && echo "$id" >>"$tmp/$1.ids"
}
submit_all() {  # submit_all TAG: submits every spec, ids in $tmp/TAG.ids
  : >"$tmp/$1.ids"
  for i in $(seq 1 $jobs); do submit_one "$1" "$i"; done
}
ended() {  # ended: how many jobs have ended (any final state); -1 if the server is down
  local out
  out=$("$bin/rad" list --server "$addr" 2>/dev/null) || { echo -1; return; }
  echo "$out" | grep -c -E ' (succeeded|failed|cancelled) '
}
fetch_all() {  # fetch_all TAG
  local i=0
  while read -r id; do
    i=$((i + 1))
    "$bin/rad" fetch "$id" --server "$addr" --out "$tmp/$1/$i" 2>>"$tmp/fetch.err" ||
      echo "fetch of $1 job $i ($id) failed: $(tail -1 "$tmp/fetch.err")"
  done <"$tmp/$1.ids"
}

# --- The clean run ---
start_server "$tmp/clean" 127.0.0.1:0
worker_cmd[0]="$bin/rad-baker serve --server $addr --cache-dir $tmp/cache/clean-b"
worker_cmd[1]="$bin/rad-tracer serve --server $addr --cache-dir $tmp/cache/clean-t --parallel 1"
start_worker 0
start_worker 1
t0=$SECONDS
submit_all clean
until [ "$(ended)" = $jobs ]; do sleep 0.5; done
echo "clean run: $jobs jobs in $((SECONDS - t0)) s"
fetch_all clean
kill -TERM "$server_pid" "${worker_pid[0]}" "${worker_pid[1]}"
wait "$server_pid" "${worker_pid[0]}" "${worker_pid[1]}" 2>/dev/null

# --- The chaos run: 4 bakers (slots 0-3), 2 tracers (4, 5) ---
start_server "$tmp/chaos" 127.0.0.1:0
listen="$addr"
for s in 0 1 2 3; do
  worker_cmd[$s]="$bin/rad-baker serve --server $addr --cache-dir $tmp/cache/b$s --drain-seconds 1"
done
for s in 4 5; do
  worker_cmd[$s]="$bin/rad-tracer serve --server $addr --cache-dir $tmp/cache/t$s --parallel 1 --drain-seconds 1"
done
for s in 0 1 2 3 4 5; do start_worker $s; done
: >"$tmp/chaos.ids"
submitted=0
peak=0
sample_rss() {
  local r
  r=$(ps -o rss= -p "$server_pid" 2>/dev/null | tr -d ' ')
  [ -n "$r" ] && [ "$r" -gt "$peak" ] && peak=$r
}
t0=$SECONDS
server_events=("SIGKILL" "SIGKILL" "SIGTERM")
next_server=$((SECONDS + 6))
next_worker=$SECONDS
next_submit=$SECONDS
kills=0
RANDOM=15  # the same sequence of victims every run
while :; do
  sample_rss
  if [ $submitted -lt $jobs ] && [ $SECONDS -ge $next_submit ] &&
    submit_one chaos $((submitted + 1)); then
    submitted=$((submitted + 1))
    next_submit=$((SECONDS + 2 + submitted % 2))  # 2 or 3 s apart, 2.5 s on average
  fi
  n=$(ended)
  [ $submitted = $jobs ] && [ "$n" = $jobs ] && break
  if [ $((SECONDS - t0)) -gt 900 ]; then echo "FAIL: chaos run did not end in 15 minutes"; fail=1; break; fi
  if [ ${#server_events[@]} -gt 0 ] && [ $SECONDS -ge $next_server ] && [ "$n" -ge 0 ]; then
    sig=${server_events[0]}
    server_events=("${server_events[@]:1}")
    echo "chaos: $sig to rad-server after $((SECONDS - t0)) s ($n of $jobs jobs ended)"
    kill -"${sig#SIG}" "$server_pid"
    wait "$server_pid" 2>/dev/null
    start_server "$tmp/chaos" "$listen"
    next_server=$((SECONDS + 8))
  fi
  # Kills go on until the last job is submitted, every server event happened and at least 10
  # workers were killed; then the farm is left alone to finish.
  calm=$([ $submitted = $jobs ] && [ ${#server_events[@]} = 0 ] && [ $kills -ge 10 ] && echo 1)
  if [ -z "$calm" ] && [ $SECONDS -ge $next_worker ]; then
    slot=$((RANDOM % 6))
    sig=$([ $((RANDOM % 2)) = 0 ] && echo KILL || echo TERM)
    kill -"$sig" "${worker_pid[$slot]}" 2>/dev/null
    [ "$sig" = TERM ] && { timeout 10 tail --pid="${worker_pid[$slot]}" -f /dev/null || kill -9 "${worker_pid[$slot]}"; }
    wait "${worker_pid[$slot]}" 2>/dev/null
    start_worker "$slot"
    kills=$((kills + 1))
    next_worker=$((SECONDS + 2 + RANDOM % 2))
  fi
  sleep 0.5
done
echo "chaos run: $jobs jobs in $((SECONDS - t0)) s, $kills worker kills, 3 server stops"
check "every server event happened" test ${#server_events[@]} = 0
check "at least 8 workers were killed" test "$kills" -ge 8
fetch_all chaos
echo "rad-server peak RSS over the chaos run: $((peak / 1024)) MiB"
check "server peak RSS under 1 GiB" test "$peak" -lt 1048576

ok=0
for i in $(seq 1 $jobs); do
  c="$tmp/clean/$i" x="$tmp/chaos/$i"
  same=1
  for f in image.exr lightmaps/page_000.exr; do
    idiff -fail 0 -warn 0 "$c/$f" "$x/$f" >/dev/null 2>&1 || { same=0; echo "FAIL: job $i: $f differs from the clean run"; }
  done
  [ $same = 1 ] && ok=$((ok + 1))
done
check "all $jobs jobs succeeded with outputs identical to the clean run ($ok)" test "$ok" = $jobs
check "no job failed (no task used up its attempts)" bash -c "! '$bin/rad' list --server '$addr' | grep -q ' failed '"
check "leases were lost and taken back" grep -q "event=worker_disconnected" "$tmp/server.log"

kill -TERM "$server_pid" 2>/dev/null
[ $fail = 0 ] && echo "all chaos tests passed"
exit $fail
