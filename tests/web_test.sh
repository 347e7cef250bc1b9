#!/usr/bin/env bash
# The web UI and its API with real processes on loopback (docs/web.md): rad-server --http, a
# baker and a tracer, a Cornell box job submitted with `rad submit`;
# - a real browser (web/test/browser_test.mjs: Debian's chromium through playwright-core)
#   watches the dashboard advance through the bake's passes live and the walk-through refresh
#   after each pass, then screenshots the canvas at the job's camera; that picture is compared
#   with a lightmap-only render of the same camera by rad-tracer (trace.max_depth 0, the same
#   clip tone mapping): mean absolute difference under 3% of the image's mean;
# - the JSON API and Server-Sent Events with curl; cancel by POST (and refused without the
#   X-Rad-Request header); file paths that leave the job refused;
# - a server on a non-loopback address: refused without TLS unless --insecure; with a client
#   token, pages and API refused without it, accepted with the Bearer header or the login
#   form's HttpOnly SameSite cookie;
# - HTTPS with --tls-cert; `rad render --http` prints the viewer's URL and serves it.
# Usage: web_test.sh BUILD_BIN_DIR SOURCE_DIR [PICTURES_DIR]  (PICTURES_DIR: keep the
# screenshots, e.g. docs/images for the README)
set -u
bin="$1"
src="$2"
pictures="${3:-}"
. "$(dirname "$0")/cli_lib.sh"
scratch
scene="$src/scenes/cornell_box/cornell_box.obj"
W=256
H=256

start_server() {  # start_server DATA [args]: sets server_pid, addr (gRPC), web (HOST:PORT)
  local data="$1"
  shift
  rm -f "$tmp/ready"
  : >"$tmp/server.log"
  "$bin/rad-server" --listen 127.0.0.1:0 --data "$data" --ready-file "$tmp/ready" "$@" \
    >"$tmp/server.log" 2>&1 &
  server_pid=$!
  pids+=("$server_pid")
  for _ in $(seq 1 200); do [ -s "$tmp/ready" ] && break; sleep 0.05; done
  addr=$(cat "$tmp/ready")
  web=$(grep -o 'event=http address=[^ ]*' "$tmp/server.log" | tail -1 | cut -d= -f3)
}
code() {  # code URL [curl args]: the HTTP status
  local url="$1"
  shift
  curl -s -o "$tmp/body" -w '%{http_code}' "$@" "$url"
}
is() {  # is WHAT GOT WANT
  if [ "$2" = "$3" ]; then echo "ok: $1 ($2)"; else echo "FAIL: $1: got $2, want $3"; head -c 400 "$tmp/body" 2>/dev/null; echo; fail=1; fi
}

# --- The browser: a bake watched live, the viewer against rad-tracer ---
start_server "$tmp/d1" --http 127.0.0.1:0
check "rad-server logs the web UI's address" test -n "$web"
"$bin/rad-baker" serve --server "$addr" --cache-dir "$tmp/cb" >"$tmp/baker.log" 2>&1 &
pids+=($!)
"$bin/rad-tracer" serve --server "$addr" --cache-dir "$tmp/ct" --parallel 1 >"$tmp/tracer.log" 2>&1 &
pids+=($!)
# Five passes that each render every hemicube (transport off): several seconds per pass on
# llvmpipe, so the browser sees them arrive one by one.
printf '{"bake": {"texel_size": 10, "hemicube_resolution": 32, "transport_memory_mb": 0, "max_passes": 5, "tolerance": 0}, "image": {"width": %d, "height": %d, "samples_per_pixel": 4}}' \
  $W $H >"$tmp/spec.json"
job=$("$bin/rad" submit "$scene" --spec "$tmp/spec.json" --server "$addr" 2>"$tmp/submit.err" | tail -1)
check "submitted" test -n "$job"
mkdir -p "$tmp/shots"
if (cd "$src/web" && node test/browser_test.mjs "http://$web" "$job" $W $H "$tmp/shots") >"$tmp/browser.out" 2>&1; then
  echo "ok: browser: $(tail -1 "$tmp/browser.out")"
else
  echo "FAIL: browser:"; cat "$tmp/browser.out"; fail=1
fi
"$bin/rad" watch "$job" --server "$addr" >/dev/null 2>&1
check "rad fetch" "$bin/rad" fetch "$job" --server "$addr" --out "$tmp/fetched"
printf '{"image": {"width": %d, "height": %d, "samples_per_pixel": 16}, "trace": {"max_depth": 0}}' $W $H >"$tmp/lm_only.json"
check "rad-tracer: lightmap-only render at the job's camera" \
  "$bin/rad-tracer" render --baked "$tmp/fetched" --spec "$tmp/lm_only.json" --out "$tmp/traced"
if [ -f "$tmp/shots/viewer.png" ] && [ -f "$tmp/traced/image.png" ]; then
  oiiotool "$tmp/shots/viewer.png" --ch R,G,B -o "$tmp/viewer_rgb.png"
  mae=$(idiff "$tmp/viewer_rgb.png" "$tmp/traced/image.png" 2>&1 | awk '/Mean error/ {print $4}')
  mean=$(oiiotool "$tmp/traced/image.png" --printstats 2>&1 | awk '/Stats Avg/ {print ($3 + $4 + $5) / 3 / 255}')
  rel=$(awk -v a="$mae" -v m="$mean" 'BEGIN { if (m > 0) printf "%.4f", a / m; else print "nan" }')
  if awk -v r="$rel" -v m="$mean" 'BEGIN { exit !(m > 0.02 && r < 0.03) }'; then
    echo "ok: viewer vs rad-tracer: mean |difference| $mae = $(awk -v r="$rel" 'BEGIN{printf "%.2f", 100*r}')% of the mean $mean"
  else
    echo "FAIL: viewer vs rad-tracer: mean |difference| $mae, image mean $mean, ratio $rel (want < 0.03)"; fail=1
  fi
else
  echo "FAIL: no viewer screenshot or tracer image"; fail=1
fi
if [ -n "$pictures" ]; then
  mkdir -p "$pictures"
  cp "$tmp/shots/dashboard.png" "$tmp/shots/job.png" "$tmp/shots/view_full.png" "$pictures/" 2>/dev/null
fi

# --- The API without a browser ---
u="http://$web/api/v1"
is "GET /api/v1/jobs" "$(code "$u/jobs")" 200
check "the job is listed" grep -q "\"id\":\"$job\"" "$tmp/body"
is "GET /api/v1/jobs/ID" "$(code "$u/jobs/$job")" 200
check "the job succeeded, with outputs and passes" \
  grep -q '"state":"JOB_STATE_SUCCEEDED".*"passes":\[{"pass":1' "$tmp/body"
check "the job names its outputs" grep -q '"name":"lightmaps/page_000.exr"' "$tmp/body"
is "GET /api/v1/jobs/ID/spec" "$(code "$u/jobs/$job/spec")" 200
check "the spec as submitted" grep -q '"max_passes":5' "$tmp/body"
is "GET /api/v1/workers" "$(code "$u/workers")" 200
check "the baker is listed" grep -q '"kind":"WORKER_KIND_BAKER"' "$tmp/body"
is "unknown job" "$(code "$u/jobs/job-9-000000")" 404
is "an output" "$(code "$u/jobs/$job/files/report.json")" 200
check "report.json served as it was written" cmp "$tmp/body" "$tmp/fetched/report.json"
is "a pass's lightmap" "$(code "$u/jobs/$job/files/live/passes/3/lightmaps/page_000.exr")" 200
check "it is OpenEXR" bash -c "head -c 4 '$tmp/body' | od -An -tx1 | grep -q '76 2f 31 01'"
is "a path out of the job" "$(code "$u/jobs/$job/files/live/..%2F..%2Fjobs.sqlite")" 400
is "a file the job does not have" "$(code "$u/jobs/$job/files/nothing.exr")" 404
timeout 20 curl -sN "$u/jobs/$job/events" >"$tmp/events"
check "events: the job as data, then the end" bash -c "grep -q '^data: {\"id\":\"$job\"' '$tmp/events' && grep -q '^event: end' '$tmp/events'"
is "POST without X-Rad-Request" "$(code "$u/jobs/$job/cancel" -X POST -d '')" 403
is "POST without a body or Content-Length" "$(code "$u/jobs/$job/cancel" -X POST -H 'X-Rad-Request: 1')" 400
check "  says how to send one" grep -q "Content-Length: 0" "$tmp/body"
is "cancel of a finished job" "$(code "$u/jobs/$job/cancel" -X POST -d '' -H 'X-Rad-Request: 1')" 409
printf '{"bake": {"texel_size": 10, "max_passes": 10000, "tolerance": 0}}' >"$tmp/long.json"
long=$("$bin/rad" submit "$scene" --spec "$tmp/long.json" --server "$addr" 2>/dev/null | tail -1)
timeout 3 curl -sN "$u/jobs/$long/events" >"$tmp/events_live"
check "events of a running job arrive while it runs" grep -q "^data: {\"id\":\"$long\"" "$tmp/events_live"
is "cancel by POST" "$(code "$u/jobs/$long/cancel" -X POST -d '' -H 'X-Rad-Request: 1')" 200
check "the job is cancelled" grep -q '"state":"JOB_STATE_CANCELLED"' "$tmp/body"
for page in / "/jobs/$job" "/jobs/$job/view" /assets/viewer.js; do
  is "GET $page" "$(code "http://$web$page")" 200
done
check "pages forbid other origins" bash -c "curl -sI 'http://$web/' | grep -qi \"content-security-policy: default-src 'self'\""
kill "$server_pid"
wait "$server_pid" 2>/dev/null

# --- Off loopback: TLS or --insecure, then the token ---
echo "client-secret-0123456789" >"$tmp/client.token"
echo "worker-secret-0123456789" >"$tmp/worker.token"
expect 1 "not a loopback address" -- "$bin/rad-server" --listen 127.0.0.1:0 --data "$tmp/d2" \
  --http 0.0.0.0:0 --client-token-file "$tmp/client.token" --worker-token-file "$tmp/worker.token"
start_server "$tmp/d2" --http 0.0.0.0:0 --client-token-file "$tmp/client.token" \
  --worker-token-file "$tmp/worker.token" --insecure
port=${web##*:}
w="http://127.0.0.1:$port"
is "API without a token" "$(code "$w/api/v1/jobs")" 401
is "API with a wrong token" "$(code "$w/api/v1/jobs" -H 'Authorization: Bearer wrong')" 401
is "API with the token" "$(code "$w/api/v1/jobs" -H 'Authorization: Bearer client-secret-0123456789')" 200
is "a page without a token: to the login" "$(code "$w/jobs/x/view")" 303
is "the login page" "$(code "$w/login?next=/jobs/x/view")" 200
is "login with a wrong token" "$(code "$w/login" -d token=wrong -d next=/)" 401
is "login with the token" "$(code "$w/login" -d token=client-secret-0123456789 -d next=/ -c "$tmp/cookies" -D "$tmp/headers")" 303
check "the session cookie is HttpOnly and SameSite=Strict" \
  bash -c "grep -i '^set-cookie: rad_session=' '$tmp/headers' | grep -q 'HttpOnly; SameSite=Strict'"
check "the cookie is not the token" bash -c "! grep -q client-secret '$tmp/cookies'"
is "a page with the cookie" "$(code "$w/" -b "$tmp/cookies")" 200
is "the API with the cookie" "$(code "$w/api/v1/workers" -b "$tmp/cookies")" 200
is "cancel by POST with the cookie (no such job)" \
  "$(code "$w/api/v1/jobs/job-9-000000/cancel" -X POST -d '' -H 'X-Rad-Request: 1' -b "$tmp/cookies")" 404
is "cancel by POST without a token" "$(code "$w/api/v1/jobs/job-9-000000/cancel" -X POST -d '' -H 'X-Rad-Request: 1')" 401
kill "$server_pid"
wait "$server_pid" 2>/dev/null

# --- HTTPS ---
openssl req -x509 -newkey rsa:2048 -nodes -keyout "$tmp/key.pem" -out "$tmp/cert.pem" -days 2 \
  -subj "/CN=localhost" -addext "subjectAltName=DNS:localhost" >/dev/null 2>&1
start_server "$tmp/d3" --http 127.0.0.1:0 --tls-cert "$tmp/cert.pem" --tls-key "$tmp/key.pem"
is "HTTPS with the server's certificate" "$(code "https://localhost:${web##*:}/api/v1/jobs" --cacert "$tmp/cert.pem")" 200
is "plain HTTP to the HTTPS port is refused" "$(code "http://127.0.0.1:${web##*:}/api/v1/jobs")" 000
kill "$server_pid"
wait "$server_pid" 2>/dev/null

# --- rad render --http ---
printf '{"bake": {"texel_size": 20, "hemicube_resolution": 32}, "image": {"width": 32, "height": 32, "samples_per_pixel": 1}}' >"$tmp/small.json"
expect 2 "a loopback address" -- "$bin/rad" render "$scene" --out "$tmp/r0" --http 0.0.0.0:0
"$bin/rad" render "$scene" --spec "$tmp/small.json" --out "$tmp/r1" --http 127.0.0.1:0 --quiet >"$tmp/render.log" 2>&1 &
rp=$!
pids+=("$rp")
for _ in $(seq 1 600); do grep -q "stays at" "$tmp/render.log" && break; sleep 0.1; done
url=$(grep -o 'http://[^ ]*/view' "$tmp/render.log" | head -1)
check "rad render --http prints the viewer's URL" test -n "$url"
is "the viewer's URL answers after the render" "$(code "$url")" 200
check "rad render wrote its outputs" test -f "$tmp/r1/image.png"
kill -INT "$rp"
wait "$rp"
is "rad render --http exits 0 at Ctrl-C" "$?" 0

[ $fail = 0 ] && echo "all web tests passed"
exit $fail
