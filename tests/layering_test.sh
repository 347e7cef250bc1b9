#!/usr/bin/env bash
# The layering rule of docs/architecture.md, checked on the source tree and the client's link:
#   core/util < core/scene < core/trace < core/bake   (no GL, no gRPC anywhere in core/)
#   cas/ < rpc/ < server/ | worker/ ; client/ uses rpc/ and core/{util,scene} only
#   server/ never includes worker/ (nor worker/ server/); no file knows both GL and gRPC;
#   testing/ is included only by tests (*_test.cc outside core/, tests/, bench/, testing/).
#   The rad client links no GL library, no tracer and no solver.
# A file "knows" GL or gRPC when it includes their headers directly or through project headers.
# Usage: layering_test.sh SRC_DIR [BUILD_DIR]. Also plants violations in a copy of the tree and
# checks that each one is caught (a check that cannot fail would prove nothing).
set -uo pipefail
src=${1:?usage: layering_test.sh SRC_DIR [BUILD_DIR]}
build=${2:-}

# allowed project include prefixes for files under each directory (first match wins), into
# $allowed (no subshell: the test runs it for every file of 13 trees)
allowed_for() {
  case "$1" in
    core/util/*) allowed="core/util/" ;;
    core/scene/*) allowed="core/util/ core/scene/ radiosity/v1/job_spec.pb.h" ;;
    core/bake/*) allowed="core/util/ core/scene/ core/trace/ core/bake/ radiosity/v1/job_spec.pb.h" ;;
    core/trace/*) allowed="core/util/ core/scene/ core/trace/ radiosity/v1/job_spec.pb.h" ;;
    cas/*) allowed="core/util/ cas/" ;;
    rpc/*) allowed="core/ cas/ rpc/ radiosity/" ;;
    server/*) allowed="core/ cas/ rpc/ server/ radiosity/" ;;
    worker/*) allowed="core/ cas/ rpc/ worker/ radiosity/" ;;
    client/*) allowed="core/util/ core/scene/ cas/ rpc/ client/ radiosity/" ;;
    *) allowed="ANY" ;;
  esac
}

# check_tree DIR: prints one line per violation; returns the count
check_tree() {
  local root=$1 bad=0 f rel allowed inc ok p changed
  local -A gl grpc incs
  local files=()
  while IFS= read -r f; do files+=("${f#"$root"/}"); done < <(
    find "$root/core" "$root/cas" "$root/rpc" "$root/server" "$root/worker" "$root/client" \
         "$root/testing" -type f \( -name '*.h' -o -name '*.cc' -o -name '*.inc' \) 2>/dev/null | sort)
  for rel in "${files[@]}"; do incs[$rel]=""; gl[$rel]=0; grpc[$rel]=0; done
  # One pass over every file: "I file include" for project includes, "G file" where it includes
  # GL/EGL headers, "R file" where it includes gRPC headers.
  local kind what
  while read -r kind rel what; do
    case "$kind" in
      G) gl[$rel]=1; continue ;;
      R) grpc[$rel]=1; continue ;;
    esac
    inc=$what
    case "$inc" in core/*|cas/*|rpc/*|server/*|worker/*|client/*|testing/*|tests/*|bench/*|radiosity/*) ;;
      *) continue ;;  # third-party headers (absl/, ...)
    esac
    incs[$rel]+="$inc "
    allowed_for "$rel"
    case "$rel" in core/*) ;; *_test.cc) allowed="$allowed testing/" ;; esac
    [ "$allowed" = ANY ] && continue
    ok=0
    for p in $allowed; do [[ "$inc" == "$p"* ]] && ok=1 && break; done
    if [ $ok = 0 ]; then echo "layering: $rel includes \"$inc\" (allowed: $allowed)"; bad=$((bad+1)); fi
  done < <(cd "$root" && awk '
    /^[ \t]*#[ \t]*include[ \t]*"/ { s = $0; sub(/^[^"]*"/, "", s); sub(/".*/, "", s); print "I", FILENAME, s }
    /^[ \t]*#[ \t]*include[ \t]*[<"](EGL|GL|epoxy)\// { print "G", FILENAME }
    /^[ \t]*#[ \t]*include[ \t]*[<"](grpcpp\/|grpc\/|[^">]*\.grpc\.pb\.h)/ { print "R", FILENAME }
  ' "${files[@]}")
  # What a file knows includes what the project headers it includes know.
  changed=1
  while [ $changed = 1 ]; do
    changed=0
    for rel in "${files[@]}"; do
      for inc in ${incs[$rel]}; do
        if [ "${gl[$inc]:-0}" = 1 ] && [ "${gl[$rel]}" = 0 ]; then gl[$rel]=1; changed=1; fi
        if [ "${grpc[$inc]:-0}" = 1 ] && [ "${grpc[$rel]}" = 0 ]; then grpc[$rel]=1; changed=1; fi
      done
    done
  done
  for rel in "${files[@]}"; do
    case "$rel" in
      core/*|cas/*)
        if [ "${gl[$rel]}" = 1 ] || [ "${grpc[$rel]}" = 1 ]; then echo "layering: $rel knows GL or gRPC"; bad=$((bad+1)); fi ;;
      rpc/*|server/*|client/*)
        if [ "${gl[$rel]}" = 1 ]; then echo "layering: $rel knows GL"; bad=$((bad+1)); fi ;;
    esac
    if [ "${gl[$rel]}" = 1 ] && [ "${grpc[$rel]}" = 1 ]; then
      echo "layering: $rel knows both GL and gRPC (directly or through the headers it includes)"
      bad=$((bad+1))
    fi
  done
  return $bad
}

check_tree "$src"
violations=$?

# The client's link line: no GL, no tracer, no solver, no GL worker code.
if [ -n "$build" ]; then
  link=$(ninja -C "$build" -t commands bin/rad 2>/dev/null | tail -1)
  if [[ "$link" != *" -o bin/rad "* ]]; then
    echo "layering: no link command for bin/rad in $build (ninja -t commands)"; violations=$((violations+1))
  else
    for lib in librad_bake librad_tracer librad_trace_core librad_bake_core librad_bake_task \
               librad_trace_task librad_server libEGL libOpenGL libGL.so embree; do
      if [[ "$link" == *"$lib"* ]]; then
        echo "layering: rad links $lib: $link"; violations=$((violations+1))
      fi
    done
  fi
fi

# Self-test: every planted violation must be caught.
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
plant() {  # plant FILE LINE: copy the tree, add LINE to FILE, expect a violation naming FILE
  rm -rf "$tmp/t"; mkdir -p "$tmp/t"
  (cd "$src" && find core cas rpc server worker client testing -type f \( -name '*.h' -o -name '*.cc' -o -name '*.inc' \) \
     -exec cp --parents -t "$tmp/t" {} +)
  echo "$2" >> "$tmp/t/$1"
  local out; out=$(check_tree "$tmp/t")
  if ! grep -q "$1" <<<"$out"; then
    echo "layering: self-test: '$2' in $1 was not caught"; violations=$((violations+1))
  fi
}
plant core/bake/atlas.cc '#include "worker/bake/gl_gatherer.h"'
plant core/scene/scene.cc '#include "core/bake/atlas.h"'
plant core/trace/tiles.cc '#include "core/bake/atlas.h"'
plant core/trace/octree.cc '#include <grpcpp/grpcpp.h>'
plant server/render_service.cc '#include "worker/trace/tracer.h"'
plant worker/serve/worker_loop.cc '#include "server/job_store.h"'
plant client/client.cc '#include "core/trace/tiles.h"'
plant rpc/convert.cc '#include <EGL/egl.h>'
plant worker/bake/gl_gatherer.cc '#include <grpcpp/grpcpp.h>'
plant worker/bake/bake_task.cc '#include "rpc/auth.h"'
plant worker/serve/worker_loop.cc '#include "worker/bake/gl_gatherer.h"'
plant server/metrics.cc '#include "testing/noop_jobs.h"'
plant core/bake/atlas_test.cc '#include "testing/test_scenes.h"'

if [ $violations -gt 0 ]; then echo "layering: $violations violation(s)"; exit 1; fi
echo "layering: ok (includes point down; every planted violation caught)"
[ -n "$build" ] && echo "layering: rad links $(grep -oE '[a-z_]+/librad_[a-z_]+\.a' <<<"$link" | sort -u | tr '\n' ' ')"
exit 0
