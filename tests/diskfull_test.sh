#!/usr/bin/env bash
# A full disk (issue 15; docs/service.md "Security and limits"): rad-server with --data on a
# 48 MiB tmpfs (mounted in a private mount namespace: `unshare -m` as root, `unshare -Urm`
# otherwise) and --min-free-disk-mb 4. A job succeeds; then the disk is filled: uploads and
# submits fail with a clear RESOURCE_EXHAUSTED, the server keeps serving, the finished job's
# outputs fetch unchanged; with the disk filled to the last byte the same holds; once space
# is freed a new job succeeds with the same outputs.
# Usage: diskfull_test.sh BUILD_BIN_DIR SOURCE_DIR
set -u
if [ -z "${RAD_DISKFULL_NS:-}" ]; then
  if [ "$(id -u)" = 0 ]; then ns=(unshare -m); else ns=(unshare -Urm); fi
  exec env RAD_DISKFULL_NS=1 "${ns[@]}" bash "$0" "$@"
fi
bin="$1"
src="$2"
. "$(dirname "$0")/cli_lib.sh"
scratch
scene="$src/scenes/cornell_box/cornell_box.obj"
mkdir -p "$tmp/data"
mount -t tmpfs -o size=48m tmpfs "$tmp/data" || { echo "FAIL: cannot mount a tmpfs"; exit 1; }
trap 'umount -l "$tmp/data" 2>/dev/null; scratch_cleanup' EXIT

rm -f "$tmp/ready"
"$bin/rad-server" --listen 127.0.0.1:0 --data "$tmp/data" --ready-file "$tmp/ready" \
  --min-free-disk-mb 4 >"$tmp/server.log" 2>&1 &
server_pid=$!
pids+=("$server_pid")
for _ in $(seq 1 200); do [ -s "$tmp/ready" ] && break; sleep 0.05; done
addr=$(cat "$tmp/ready")
"$bin/rad-baker" serve --server "$addr" --cache-dir "$tmp/cache-b" >"$tmp/baker.log" 2>&1 &
pids+=($!)
"$bin/rad-tracer" serve --server "$addr" --cache-dir "$tmp/cache-t" --parallel 1 >"$tmp/tracer.log" 2>&1 &
pids+=($!)
printf '{"bake": {"texel_size": 40, "hemicube_resolution": 32}, "image": {"width": 48, "height": 48, "samples_per_pixel": 4}}' >"$tmp/spec.json"

j1=$("$bin/rad" submit "$scene" --spec "$tmp/spec.json" --server "$addr" 2>/dev/null | tail -1)
check "a job succeeds on the small disk" "$bin/rad" watch "$j1" --server "$addr"
"$bin/rad" fetch "$j1" --server "$addr" --out "$tmp/out1" 2>/dev/null
same_outputs() {  # same_outputs DIR: DIR's image and lightmap equal the first job's
  idiff -fail 0 -warn 0 "$tmp/out1/image.exr" "$1/image.exr" >/dev/null &&
    idiff -fail 0 -warn 0 "$tmp/out1/lightmaps/page_000.exr" "$1/lightmaps/page_000.exr" >/dev/null
}
avail() { df -B1 --output=avail "$tmp/data" | tail -1 | tr -d ' '; }
# Another scene (one more line: another blob to upload).
cp "$src/scenes/cornell_box/cornell_box.mtl" "$tmp/"
{ cat "$scene"; echo "# another file"; } >"$tmp/cornell_box.obj"

# --- Below the reserve: 2 MiB left ---
head -c $(($(avail) - 2 * 1048576)) /dev/zero >"$tmp/data/filler"
echo "ok: $(($(avail) / 1024)) KiB left on --data"
expect 1 "RESOURCE_EXHAUSTED.*data disk nearly full.*--min-free-disk-mb\|data disk nearly full.*--min-free-disk-mb" -- \
  "$bin/rad" submit "$tmp/cornell_box.obj" --spec "$tmp/spec.json" --server "$addr"
expect 1 "data disk nearly full" -- \
  "$bin/rad" submit "$scene" --spec "$tmp/spec.json" --server "$addr"
check "the server keeps serving" "$bin/rad" list --server "$addr"
check "the finished job fetches unchanged" bash -c "'$bin/rad' fetch '$j1' --server '$addr' --out '$tmp/out2' && $(declare -f same_outputs); tmp='$tmp' same_outputs '$tmp/out2'"

# --- Full to the last byte ---
head -c $(($(avail) + 1048576)) /dev/zero >>"$tmp/data/filler" 2>/dev/null
echo "ok: $(avail) bytes left on --data"
expect 1 "data disk nearly full" -- \
  "$bin/rad" submit "$tmp/cornell_box.obj" --spec "$tmp/spec.json" --server "$addr"
check "the server keeps serving a full disk" "$bin/rad" list --server "$addr"
check "the finished job still fetches unchanged" bash -c "'$bin/rad' fetch '$j1' --server '$addr' --out '$tmp/out3' && $(declare -f same_outputs); tmp='$tmp' same_outputs '$tmp/out3'"
check "the server is alive" kill -0 "$server_pid"

# --- Space freed: it works again ---
rm -f "$tmp/data/filler"
j2=$("$bin/rad" submit "$tmp/cornell_box.obj" --spec "$tmp/spec.json" --server "$addr" 2>"$tmp/submit.err" | tail -1)
check "after freeing space a new job is accepted" test -n "$j2"
check "and succeeds" "$bin/rad" watch "$j2" --server "$addr"
"$bin/rad" fetch "$j2" --server "$addr" --out "$tmp/out4" 2>/dev/null
check "with the same outputs" same_outputs "$tmp/out4"
check "the first job is intact" "$bin/rad" fetch "$j1" --server "$addr" --out "$tmp/out5"
kill -TERM "$server_pid"
wait "$server_pid" 2>/dev/null
[ $fail = 0 ] && echo "all disk-full tests passed"
exit $fail
