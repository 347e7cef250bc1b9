# The libraries rad-server, rad-baker and rad-tracer load (their direct NEEDED entries; apt brings
# the rest). Built by deploy/images.sh on the Debian base it makes with debootstrap; the three
# role images add their binary on top, so this layer is stored once.
ARG BASE=localhost/rad-debian:bookworm
FROM ${BASE}
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      libabsl20220623 libfmt9 libgrpc++1.51 libgrpc29 libprotobuf32 libspdlog1.10 \
      libsqlite3-0 libssl3 libopenimageio2.4 libtinygltf2d libtinyobjloader2rc10 libcpp-httplib0.11 libmeshoptimizer2d \
 && apt-get clean && rm -rf /var/lib/apt/lists/* /var/cache/apt/*.bin \
 && groupadd --gid 10001 rad \
 && useradd --uid 10001 --gid 10001 --home-dir /var/lib/rad --create-home --shell /usr/sbin/nologin rad \
 && mkdir -p /var/cache/rad && chown rad:rad /var/cache/rad
