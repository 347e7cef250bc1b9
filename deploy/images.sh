#!/usr/bin/env bash
# Builds the container images of rad-server, rad-baker and rad-tracer with podman, from the
# binaries in build/bin (make build) and a Debian base image made here with debootstrap (no image
# registry is needed or reachable).
#
#   deploy/images.sh [--bin DIR] [--tag TAG] [--mirror URL] [--rebuild-base]
#
# Images (all localhost/):
#   rad-debian:bookworm   debootstrap --variant=minbase bookworm, imported (made once, ~1 min)
#   rad-runtime:TAG       + the shared runtime libraries (gRPC, protobuf, OpenImageIO, ...)
#   rad-server:TAG        + rad-server          rad-baker:TAG  + rad-baker, Mesa EGL, glvnd
#   rad-tracer:TAG        + rad-tracer
# TAG defaults to the git commit (plus "-dirty" for a modified tree); `latest` points at it too.
# Needs root (rootful podman) and the packages `make deploy-deps` installs. Podman reads the
# settings this machine needs from deploy/containers.conf (CONTAINERS_CONF).
# Exit status: 0 built, 1 bad usage or missing input, 3 a build step failed.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/.." && pwd)
bin="$root/build/bin"
tag=""
mirror="${RAD_DEBIAN_MIRROR:-http://deb.debian.org/debian}"
rebuild_base=0
while [ $# -gt 0 ]; do
  case "$1" in
    --bin) bin=$2; shift 2 ;;
    --tag) tag=$2; shift 2 ;;
    --mirror) mirror=$2; shift 2 ;;
    --rebuild-base) rebuild_base=1; shift ;;
    -h|--help) sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "images.sh: unknown argument '$1' (see --help)" >&2; exit 1 ;;
  esac
done
export CONTAINERS_CONF="${CONTAINERS_CONF:-$here/containers.conf}"

for tool in podman debootstrap; do
  command -v "$tool" >/dev/null || { echo "images.sh: $tool is missing: run 'make deploy-deps'" >&2; exit 1; }
done
for b in rad-server rad-baker rad-tracer; do
  [ -x "$bin/$b" ] || { echo "images.sh: $bin/$b is missing: run 'make build' first" >&2; exit 1; }
done
if [ -z "$tag" ]; then
  tag=$(git -C "$root" rev-parse --short=12 HEAD 2>/dev/null || echo dev)
  git -C "$root" diff --quiet HEAD 2>/dev/null || tag="$tag-dirty"
fi

step() { echo "images.sh: $*"; }
fail() { echo "images.sh: FAILED: $*" >&2; exit 3; }

# 1. Debian base (debootstrap), unless present. The same suites as the build machine
#    (bookworm, -updates, -security), so the runtime libraries match the ones linked against.
if [ "$rebuild_base" = 1 ] || ! podman image exists localhost/rad-debian:bookworm; then
  rootfs=$(mktemp -d /tmp/rad-rootfs-XXXXXX)
  trap 'rm -rf "$rootfs"' EXIT
  step "debootstrap bookworm from $mirror (about a minute)"
  debootstrap --variant=minbase bookworm "$rootfs" "$mirror" >"$rootfs.log" 2>&1 ||
    { tail -20 "$rootfs.log" >&2; fail "debootstrap (log: $rootfs.log)"; }
  security="${mirror%/debian}/debian-security"
  cat >"$rootfs/etc/apt/sources.list" <<EOF
deb $mirror bookworm main
deb $mirror bookworm-updates main
deb $security bookworm-security main
EOF
  # Keep images small: no docs, man pages or locales from later installs; no package cache.
  cat >"$rootfs/etc/dpkg/dpkg.cfg.d/01-rad-nodoc" <<'EOF'
path-exclude /usr/share/doc/*
path-exclude /usr/share/man/*
path-exclude /usr/share/info/*
path-exclude /usr/share/locale/*
path-include /usr/share/locale/locale.alias
EOF
  rm -rf "$rootfs"/var/cache/apt/archives/*.deb "$rootfs"/var/lib/apt/lists/* \
    "$rootfs"/usr/share/doc/* "$rootfs"/usr/share/man/*
  tar -C "$rootfs" -c . | podman import --quiet - localhost/rad-debian:bookworm >/dev/null ||
    fail "podman import"
  rm -rf "$rootfs" "$rootfs.log"
  trap - EXIT
fi

# 2. The build context: the Containerfiles and the three binaries (stripped copies; the
#    debug information stays in build/bin for crash reports).
ctx=$(mktemp -d /tmp/rad-images-XXXXXX)
trap 'rm -rf "$ctx"' EXIT
mkdir -p "$ctx/bin"
for b in rad-server rad-baker rad-tracer; do
  strip --strip-debug -o "$ctx/bin/$b" "$bin/$b"
done
cp "$here"/containers/*.Containerfile "$ctx/"

build() {  # build ROLE [podman build args...]: localhost/rad-ROLE:TAG from ROLE.Containerfile
  local role=$1; shift
  step "building localhost/rad-$role:$tag"
  podman build --pull=never --quiet -f "$ctx/$role.Containerfile" -t "localhost/rad-$role:$tag" \
    -t "localhost/rad-$role:latest" "$@" "$ctx" >/dev/null || fail "podman build rad-$role"
}
build runtime --build-arg BASE=localhost/rad-debian:bookworm
for role in server baker tracer; do
  build "$role" --build-arg RUNTIME="localhost/rad-runtime:$tag"
  # Every library the binary needs must resolve inside its image.
  missing=$(podman run --rm --pull=never --entrypoint /bin/sh "localhost/rad-$role:$tag" \
    -c "ldd /usr/local/bin/rad-$role | grep 'not found' || true")
  [ -z "$missing" ] || fail "rad-$role: libraries missing in the image: $missing"
  podman run --rm --pull=never "localhost/rad-$role:$tag" --help >/dev/null ||
    fail "rad-$role --help does not run in its image"
done
step "built (tag $tag; also :latest):"
podman images --filter reference='localhost/rad-*' --format '  {{.Repository}}:{{.Tag}}  {{.Size}}' |
  grep -E ":($tag|bookworm) " || true
