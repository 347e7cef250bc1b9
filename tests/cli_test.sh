#!/usr/bin/env bash
# rad-baker from the command line: bad input gets a clear message and exit 1, usage errors 2,
# a good bake exit 0 with its outputs. Usage: cli_test.sh BUILD_BIN_DIR SOURCE_DIR
set -u
bin="$1/rad-baker"
src="$2"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
. "$(dirname "$0")/cli_lib.sh"
printf 'newmtl w\nKd 0.5 0.5 0.5\nnewmtl l\nKd 0 0 0\nKe 1 1 1\n' > "$tmp/m.mtl"
printf 'mtllib m.mtl\nusemtl w\nv 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n' > "$tmp/nan.obj"
printf 'mtllib m.mtl\nusemtl w\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n' > "$tmp/idx.obj"
printf '{"bake": {"texel_sise": 1}}' > "$tmp/unknown.json"
printf '{"bake": {"texel_size": -1}}' > "$tmp/negative.json"
# A small closed room with a light: quick to bake.
cat > "$tmp/room.obj" <<'OBJ'
mtllib m.mtl
usemtl w
v 0 0 0
v 1 0 0
v 1 0 1
v 0 0 1
v 0 1 0
v 1 1 0
v 1 1 1
v 0 1 1
f 1 4 3 2
f 5 6 7 8
f 1 5 8 4
f 2 3 7 6
f 1 2 6 5
f 4 8 7 3
usemtl l
v 0.4 0.99 0.4
v 0.6 0.99 0.4
v 0.6 0.99 0.6
v 0.4 0.99 0.6
f 9 10 11 12
OBJ
expect 1 "nan.obj:4:" -- "$bin" bake "$tmp/nan.obj" --out "$tmp/o1"
expect 1 "out of range" -- "$bin" bake "$tmp/idx.obj" --out "$tmp/o2"
expect 1 "no such file" -- "$bin" bake "$tmp/absent.obj" --out "$tmp/o3"
expect 1 "texel_sise" -- "$bin" bake "$tmp/room.obj" --spec "$tmp/unknown.json" --out "$tmp/o4"
expect 1 "bake.texel_size=-1" -- "$bin" bake "$tmp/room.obj" --spec "$tmp/negative.json" --out "$tmp/o5"
expect 2 "required" -- "$bin" bake "$tmp/room.obj"
printf '{"bake": {"texel_size": 0.1, "hemicube_resolution": 16}, "probes": [{"position": [0.5, 0, 0.5], "normal": [0, 1, 0]}, {"position": [9, 9, 9], "normal": [0, 1, 0]}]}' > "$tmp/ok.json"
expect 0 "done" -- "$bin" bake "$tmp/room.obj" --spec "$tmp/ok.json" --out "$tmp/ok"
# The EGL device platform (what NVIDIA GPUs use) works on Mesa too: device 0 is llvmpipe.
expect 0 "egl_platform=device 0" -- "$bin" bake "$tmp/room.obj" --spec "$tmp/ok.json" --out "$tmp/dev" --gpu 0
expect 1 "EGL device" -- "$bin" bake "$tmp/room.obj" --out "$tmp/o6" --gpu 99
for f in report.json scene.gltf scene.bin lightmaps/page_000.exr; do
  [ -s "$tmp/ok/$f" ] || { echo "FAIL: missing $f"; fail=1; }
done
# The far probe has no surface: an error string, and the bake still succeeded.
grep -q '"error"' "$tmp/ok/report.json" || { echo "FAIL: probe without surface has no error"; fail=1; }
grep -q '"gl"' "$tmp/ok/report.json" || { echo "FAIL: report lacks gl"; fail=1; }
exit $fail
