#!/usr/bin/env bash
# The compose stack end to end (`make deploy-smoke`): builds the images (deploy/images.sh),
# starts deploy/compose.yaml (server + 2 bakers + 1 tracer, tokens, a data volume) under a
# private project name and free ports, runs a Cornell box job through it with the host's `rad`
# over TLS (the certificate from make-tokens.sh; plaintext is refused), checks the image
# against a local bake + render of the same spec (bit for bit), scales the bakers to 3,
# scrapes /metrics, restarts the server container (job kept, workers back), bakes in the baker
# image with a read-only root filesystem, stops every container with SIGTERM (exit status 0
# expected) and tears everything down (containers, network, volume), also on failure.
#
#   deploy/smoke.sh [--no-build] [--keep]     --keep: leave the stack up, skip the SIGTERM
#                                             checks (prints how to remove it)
# Exit status: 0 every check passed, 1 a check failed, 3 the stack could not be set up.
set -uo pipefail

here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/.." && pwd)
bin="$root/build/bin"
build=1
keep=0
for a in "$@"; do
  case "$a" in
    --no-build) build=0 ;;
    --keep) keep=1 ;;
    *) echo "smoke.sh: unknown argument '$a'" >&2; exit 1 ;;
  esac
done
export CONTAINERS_CONF="${CONTAINERS_CONF:-$here/containers.conf}"
for tool in podman podman-compose curl idiff python3; do
  command -v "$tool" >/dev/null || { echo "smoke.sh: $tool is missing: run 'make deploy-deps'" >&2; exit 3; }
done

tmp=$(mktemp -d /tmp/rad-smoke-XXXXXX)
project="radsmoke$$"
export COMPOSE_PROJECT_NAME=$project
export RAD_SECRETS_DIR="$tmp/secrets" RAD_BAKERS=2 RAD_TRACERS=1 RAD_TRACER_CPUS=1
read -r RAD_PORT RAD_METRICS_PORT < <(python3 -c '
import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(("127.0.0.1", 0))
print(*[x.getsockname()[1] for x in s])')
export RAD_PORT RAD_METRICS_PORT
compose() { (cd "$here" && podman-compose -p "$project" -f compose.yaml "$@"); }
teardown() {
  if [ "$keep" = 1 ]; then
    echo "smoke.sh: stack left up; to remove it:"
    echo "  export CONTAINERS_CONF=$CONTAINERS_CONF; podman ps -aq --filter label=io.podman.compose.project=$project | xargs podman rm -f"
    echo "  podman volume rm ${project}_rad-data; podman network rm ${project}_default; rm -rf $tmp"
    return
  fi
  # (podman-compose 1.0.3's down removes only the replicas the compose file names now: the
  # scaled-up baker goes by its project label.)
  podman ps -aq --filter "label=io.podman.compose.project=$project" | xargs -r podman rm -f -t 5 >/dev/null 2>&1
  compose down -v -t 5 >"$tmp/down.log" 2>&1
  podman volume rm -f "${project}_rad-data" >/dev/null 2>&1
  podman network rm -f "${project}_default" >/dev/null 2>&1
  rm -rf "$tmp"
}
trap teardown EXIT
fail=0
. "$root/tests/cli_lib.sh"
die() { echo "smoke.sh: $*" >&2; for c in $(podman ps -a --filter "label=io.podman.compose.project=$project" --format '{{.Names}}'); do echo "--- $c"; podman logs --tail 20 "$c" 2>&1; done; exit 3; }

t0=$(date +%s)
if [ "$build" = 1 ]; then "$here/images.sh" || exit 3; fi
"$here/make-tokens.sh" "$RAD_SECRETS_DIR" >/dev/null

# The job: the service test's small Cornell box (about 10 s of llvmpipe work).
spec="$tmp/spec.json"
printf '{"bake": {"texel_size": 20, "hemicube_resolution": 32}, "image": {"width": 64, "height": 64, "samples_per_pixel": 4}}' >"$spec"
printf '{"image": {"width": 64, "height": 64, "samples_per_pixel": 4}}' >"$tmp/trace_only.json"
scene="$root/scenes/cornell_box/cornell_box.obj"

echo "smoke.sh: starting project $project (gRPC 127.0.0.1:$RAD_PORT, metrics 127.0.0.1:$RAD_METRICS_PORT)"
compose up -d >"$tmp/up.log" 2>&1 || { cat "$tmp/up.log"; die "podman-compose up failed"; }
server="127.0.0.1:$RAD_PORT"
token="$RAD_SECRETS_DIR/client.token"
ca="$RAD_SECRETS_DIR/tls.crt"  # the server's self-signed certificate (make-tokens.sh)
workers() { "$bin/rad" workers --server "$server" --token-file "$token" --tls-ca "$ca" 2>/dev/null; }
for _ in $(seq 1 120); do [ "$(workers | wc -l)" -ge 3 ] && break; sleep 0.5; done
check "3 workers registered (2 bakers, 1 tracer)" test "$(workers | wc -l)" = 3
check "the API is TLS: a client without the certificate cannot connect" bash -c \
  "! '$bin/rad' workers --server '$server' --token-file '$token' --insecure"
check "the tracer uses its container's CPU limit (1 core), not the host's cores" bash -c \
  "'$bin/rad' workers --json --server '$server' --token-file '$token' --tls-ca '$ca' | grep -q '\"kind\": *\"WORKER_KIND_TRACER\".*\"threads\": *1[,}]'"

# Meanwhile, the reference on the host: the same spec baked and rendered locally.
"$bin/rad-baker" bake "$scene" --spec "$spec" --out "$tmp/local" >"$tmp/local.log" 2>&1 &&
  "$bin/rad-tracer" render --baked "$tmp/local" --spec "$tmp/trace_only.json" \
    --out "$tmp/local/render" >>"$tmp/local.log" 2>&1 &
ref=$!

id=$("$bin/rad" submit "$scene" --spec "$spec" --server "$server" --token-file "$token" --tls-ca "$ca" 2>"$tmp/submit.err" | tail -1)
[ -n "$id" ] || { cat "$tmp/submit.err"; die "rad submit failed"; }
check "job $id succeeded (rad watch)" "$bin/rad" watch "$id" --server "$server" --token-file "$token" --tls-ca "$ca"
check "rad fetch" "$bin/rad" fetch "$id" --server "$server" --token-file "$token" --tls-ca "$ca" --out "$tmp/job"
wait "$ref" || { cat "$tmp/local.log"; die "the local reference bake failed"; }
check "container image == local bake + render, bit for bit" idiff -fail 0 -warn 0 "$tmp/local/render/image.exr" "$tmp/job/image.exr"
check "container lightmap == local lightmap, bit for bit" idiff -fail 0 -warn 0 "$tmp/local/lightmaps/page_000.exr" "$tmp/job/lightmaps/page_000.exr"
check "the containers' bakers ran Mesa llvmpipe through EGL" grep -q '"gl_renderer": "llvmpipe' "$tmp/job/report.json"

# Scale the bakers up.
RAD_BAKERS=3 compose up -d baker >"$tmp/scale.log" 2>&1
for _ in $(seq 1 120); do [ "$(workers | grep -c baker)" -ge 3 ] && break; sleep 0.5; done
check "scaled to 3 bakers" test "$(workers | grep -c baker)" = 3

curl -sf "http://127.0.0.1:$RAD_METRICS_PORT/metrics" >"$tmp/metrics.txt"
check "metrics: 3 bakers, 1 tracer, 1 succeeded job, hemicubes and rays counted" bash -c "
  grep -q '^rad_workers{kind=\"baker\"} 3$' '$tmp/metrics.txt' &&
  grep -q '^rad_workers{kind=\"tracer\"} 1$' '$tmp/metrics.txt' &&
  grep -q '^rad_jobs{state=\"succeeded\"} 1$' '$tmp/metrics.txt' &&
  grep -q '^rad_hemicubes_gathered_total [1-9]' '$tmp/metrics.txt' &&
  grep -q '^rad_rays_traced_total [1-9]' '$tmp/metrics.txt'"
server_ctr=$(podman ps --filter "label=io.podman.compose.project=$project" \
  --filter "label=com.docker.compose.service=server" --format '{{.Names}}')
check "the server logs JSON lines" bash -c "podman logs '$server_ctr' 2>&1 | grep -q '^{.*\"component\":\"rad-server\"'"

# The server container restarted: the job and its outputs are on the volume, the workers
# reconnect by themselves.
podman restart -t 20 "$server_ctr" >/dev/null
for _ in $(seq 1 120); do [ "$(workers | wc -l)" -ge 4 ] && break; sleep 0.5; done
check "after a server restart all 4 workers are back" test "$(workers | wc -l)" = 4
check "after a server restart the job's image is still there" bash -c \
  "'$bin/rad' fetch '$id' --server '$server' --token-file '$token' --tls-ca '$ca' --out '$tmp/job2' && idiff -fail 0 -warn 0 '$tmp/job/image.exr' '$tmp/job2/image.exr'"

# The Kubernetes pods run with a read-only root filesystem (only /tmp, the cache and the data
# volume writable): a bake in the baker image under the same constraint writes nothing else.
mkdir -p "$tmp/ro" && chmod 0777 "$tmp/ro"
printf '{"bake": {"texel_size": 40, "hemicube_resolution": 16}}' >"$tmp/ro/spec.json"
podman run --rm --pull=never --read-only --read-only-tmpfs=false --tmpfs /tmp \
  -v "$root/scenes/cornell_box:/scene:ro" -v "$tmp/ro:/out" --entrypoint /usr/local/bin/rad-baker \
  "localhost/rad-baker:${RAD_TAG:-latest}" bake /scene/cornell_box.obj --spec /out/spec.json --out /out/bake \
  >"$tmp/ro.log" 2>&1
check "a bake in the baker image with a read-only root filesystem" bash -c \
  "test -s '$tmp/ro/bake/lightmaps/page_000.exr' && ! grep -i 'read-only\|failed to create' '$tmp/ro.log'"

# Every container gets SIGTERM (its PID 1 is the rad binary) and must exit 0 (not with
# --keep: the stack stays up).
if [ "$keep" = 0 ]; then
  ctrs=$(podman ps --filter "label=io.podman.compose.project=$project" --format '{{.Names}}')
  podman stop -t 40 $ctrs >/dev/null
  for c in $ctrs; do
    check "$c exits 0 on SIGTERM" test "$(podman inspect -f '{{.State.ExitCode}}' "$c")" = 0
  done
fi
echo "smoke.sh: $(( $(date +%s) - t0 )) s in all"
[ "$fail" = 0 ] && echo "smoke.sh: all checks passed" || echo "smoke.sh: some checks FAILED"
exit "$fail"
