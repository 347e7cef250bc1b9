#!/usr/bin/env bash
# rad-tracer from the command line on a quick bake: outputs, report fields, clear errors
# (exit 1) for bad bake directories, specs and tiles; usage errors exit 2. Views that see
# mostly background or back faces are warned about (rad-tracer's log, report.json, rad render).
# Usage: tracer_cli_test.sh BUILD_BIN_DIR SOURCE_DIR
set -u
baker="$1/rad-baker"
tracer="$1/rad-tracer"
src="$2"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
. "$(dirname "$0")/cli_lib.sh"
printf '{"image": {"width": 48, "height": 40, "samples_per_pixel": 4}, "bake": {"texel_size": 40, "hemicube_resolution": 16, "max_passes": 3}}' > "$tmp/bake.json"
"$baker" bake "$src/scenes/cornell_glossy/cornell_glossy.obj" --spec "$tmp/bake.json" --out "$tmp/bake" >/dev/null 2>&1 || { echo "FAIL: bake"; exit 1; }
expect 0 "rendered" -- "$tracer" render --baked "$tmp/bake" --out "$tmp/r"
for f in image.exr image.png report.json; do
  [ -s "$tmp/r/$f" ] || { echo "FAIL: missing $f"; fail=1; }
done
for key in '"octree"' '"rays"' '"estimated_error"' '"per_second"' '"skipped"' '"build_seconds"' '"cpu"'; do
  grep -q "$key" "$tmp/r/report.json" || { echo "FAIL: report lacks $key"; fail=1; }
done
grep -q '"width": 48' "$tmp/r/report.json" || { echo "FAIL: bake's image settings not used"; fail=1; }
# The spec overrides image settings; bake settings cannot change; probes belong to the bake.
printf '{"image": {"width": 16, "height": 16, "samples_per_pixel": 1}, "trace": {"tile_size": 8}}' > "$tmp/small.json"
expect 0 "rendered 4 tiles" -- "$tracer" render --baked "$tmp/bake" --spec "$tmp/small.json" --out "$tmp/s"
printf '{"bake": {"texel_size": 5}}' > "$tmp/rebake.json"
expect 1 "a finished bake cannot change" -- "$tracer" render --baked "$tmp/bake" --spec "$tmp/rebake.json" --out "$tmp/x1"
printf '{"probes": [{"position": [0, 0, 0], "normal": [0, 1, 0]}]}' > "$tmp/probes.json"
expect 1 "probes: belong to the bake" -- "$tracer" render --baked "$tmp/bake" --spec "$tmp/probes.json" --out "$tmp/x2"
printf '{"trace": {"glossy_rayz": 4}}' > "$tmp/unknown.json"
expect 1 "glossy_rayz" -- "$tracer" render --baked "$tmp/bake" --spec "$tmp/unknown.json" --out "$tmp/x3"
printf '{"trace": {"glossy_rays": 0}}' > "$tmp/zero.json"
expect 1 "trace.glossy_rays=0" -- "$tracer" render --baked "$tmp/bake" --spec "$tmp/zero.json" --out "$tmp/x4"
expect 1 "not a bake directory" -- "$tracer" render --baked "$tmp/nothing" --out "$tmp/x5"
expect 2 "required" -- "$tracer" render --baked "$tmp/bake"
# One tile alone, and the octree debug view.
expect 0 "rendered 1 tiles" -- "$tracer" render-tile --baked "$tmp/bake" --spec "$tmp/small.json" --tile 8,0 --out "$tmp/t"
[ -s "$tmp/t/tile_8_0.exr" ] || { echo "FAIL: missing tile_8_0.exr"; fail=1; }
expect 1 "must be a tile corner" -- "$tracer" render-tile --baked "$tmp/bake" --spec "$tmp/small.json" --tile 3,0 --out "$tmp/x6"
expect 2 "expected X,Y" -- "$tracer" render-tile --baked "$tmp/bake" --tile 3 --out "$tmp/x7"
expect 0 "octree" -- "$tracer" octree-view --baked "$tmp/bake" --out "$tmp/v"
[ -s "$tmp/v/octree.png" ] || { echo "FAIL: missing octree.png"; fail=1; }
# A diffuse-only scene reports the skipped reflection rays.
printf '{"image": {"width": 16, "height": 16, "samples_per_pixel": 1}, "bake": {"texel_size": 40, "hemicube_resolution": 16, "max_passes": 2}}' > "$tmp/d.json"
"$baker" bake "$src/scenes/cornell_box/cornell_box.obj" --spec "$tmp/d.json" --out "$tmp/dbake" >/dev/null 2>&1 || { echo "FAIL: bake 2"; exit 1; }
expect 0 "rendered" -- "$tracer" render --baked "$tmp/dbake" --out "$tmp/d"
grep -q "no glossy or specular material" "$tmp/d/report.json" || { echo "FAIL: no skip reason"; fail=1; }
# What the camera sees. The box (mm) is open towards -z, its back wall at z = 559.2: the
# default view (from -z) sees the inside; from +z the back wall's outside (back faces, black);
# looking away from the box, nothing.
view() { python3 -c "import json,sys; v=json.load(open(sys.argv[1]))['view']; print(v['background_fraction'], v['back_face_fraction'], len(v['warnings']))" "$1"; }
read -r bg bf nw < <(view "$tmp/d/report.json")
check "default view: the inside of the box, no warning (background $bg, back faces $bf)" \
  python3 -c "import sys; sys.exit(not ($bg < 0.9 and $bf < 0.01 and $nw == 0))"
printf '{"camera": {"position": [278, 273, 1500], "look_at": [278, 273, 0]}}' > "$tmp/behind.json"
expect 0 "shows back faces" -- "$tracer" render --baked "$tmp/dbake" --spec "$tmp/behind.json" --out "$tmp/behind"
read -r bg bf nw < <(view "$tmp/behind/report.json")
check "from behind the back wall: back faces $bf >= 0.5, one warning in report.json" \
  python3 -c "import sys; sys.exit(not ($bf >= 0.5 and $nw == 1))"
printf '{"camera": {"position": [278, 273, -800], "look_at": [278, 273, -2000]}}' > "$tmp/away.json"
expect 0 "100% of the image is background" -- "$tracer" render --baked "$tmp/dbake" --spec "$tmp/away.json" --out "$tmp/away"
# rad render says it too (from the job's report.json).
printf '{"image": {"width": 16, "height": 16, "samples_per_pixel": 1}, "bake": {"texel_size": 40, "hemicube_resolution": 16, "max_passes": 2}, "camera": {"position": [278, 273, 1500], "look_at": [278, 273, 0]}}' > "$tmp/rbehind.json"
expect 0 "rad render: warning: .*shows back faces" -- "$1/rad" render "$src/scenes/cornell_box/cornell_box.obj" --spec "$tmp/rbehind.json" --out "$tmp/rr" --quiet
# Without cameras: the default view looks through the opening, also for the box mirrored in z
# (open towards +z, as Morgan McGuire's CornellBox-Original.obj), which a fixed view from -z
# would see from behind.
mkdir -p "$tmp/mirror"
cp "$src/scenes/cornell_box/cornell_box.mtl" "$tmp/mirror/"
awk '$1 == "v" { print "v", $2, $3, -$4; next }
     $1 == "f" { printf "f"; for (i = NF; i > 1; --i) printf " %s", $i; print ""; next }
     { print }' "$src/scenes/cornell_box/cornell_box.obj" >"$tmp/mirror/box.obj"
"$baker" bake "$tmp/mirror/box.obj" --spec "$tmp/d.json" --out "$tmp/mb" >/dev/null 2>&1 || { echo "FAIL: mirrored bake"; fail=1; }
expect 0 "rendered" -- "$tracer" render --baked "$tmp/mb" --out "$tmp/mr"
read -r bg bf nw < <(view "$tmp/mr/report.json")
check "the mirrored box's default view sees its inside (background $bg, back faces $bf)" \
  python3 -c "import sys; sys.exit(not ($bg < 0.9 and $bf < 0.01 and $nw == 0))"
# The file's own cameras (glTF): the box as glTF (the bake's scene.gltf) with two cameras,
# "front" (the official Cornell camera: z = -800 looking +z) and "behind" (z = 1500 looking -z).
cp -r "$tmp/dbake" "$tmp/camscene"
python3 - "$tmp/camscene/scene.gltf" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
d.pop("extras", None)
n = len(d["nodes"])
d["nodes"] += [{"camera": 0, "translation": [278, 273, -800], "rotation": [0, 1, 0, 0]},
               {"camera": 1, "translation": [278, 273, 1500]}]
d["scenes"][0]["nodes"] += [n, n + 1]
d["cameras"] = [{"name": n, "type": "perspective", "perspective": {"yfov": 0.686, "znear": 1}}
                for n in ("front", "behind")]
json.dump(d, open(sys.argv[1], "w"))
PY
expect 0 "done out=" -- "$baker" bake "$tmp/camscene/scene.gltf" --spec "$tmp/d.json" --out "$tmp/cb"
check "the bake uses the file's first camera" python3 -c "
import json, sys; c = json.load(open('$tmp/cb/report.json'))['settings']['camera']
sys.exit(not (c['name'] == 'front' and c['position'] == [278, 273, -800] and abs(c['vertical_fov_deg'] - 39.305) < 0.01))"
expect 0 "rendered" -- "$tracer" render --baked "$tmp/cb" --out "$tmp/cr"
read -r bg bf nw < <(view "$tmp/cr/report.json")
check "the file's camera sees the inside of the box (background $bg, back faces $bf)" \
  python3 -c "import sys; sys.exit(not ($bg < 0.5 and $bf < 0.01 and $nw == 0))"
printf '{"camera": {"name": "behind"}}' > "$tmp/named.json"
expect 0 "shows back faces" -- "$tracer" render --baked "$tmp/cb" --spec "$tmp/named.json" --out "$tmp/cn"
expect 1 'no camera "side" (it has "front", "behind")' -- "$1/rad" render "$tmp/camscene/scene.gltf" --camera side --out "$tmp/rx" --quiet
exit $fail
