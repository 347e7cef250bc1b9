# rad-baker serve: radiosity gathers on headless OpenGL through EGL.
# CPU: Mesa's llvmpipe (libegl-mesa0 + libgl1-mesa-dri, the surfaceless platform).
# NVIDIA: glvnd's libEGL here dispatches to the host driver's libEGL_nvidia, which the NVIDIA
# container toolkit mounts when NVIDIA_DRIVER_CAPABILITIES includes "graphics"; run with
# `--gpu 0` (EGL device platform) - see deploy/README.md.
ARG RUNTIME=localhost/rad-runtime:latest
FROM ${RUNTIME}
USER root
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      libegl1 libopengl0 libegl-mesa0 libgl1-mesa-dri \
 && apt-get clean && rm -rf /var/lib/apt/lists/* /var/cache/apt/*.bin
COPY bin/rad-baker /usr/local/bin/rad-baker
# Shader caches (Mesa: $XDG_CACHE_HOME/mesa_shader_cache; NVIDIA: its own path) under /tmp,
# which stays writable with a read-only root filesystem (a tmpfs/emptyDir there).
ENV NVIDIA_VISIBLE_DEVICES=all \
    NVIDIA_DRIVER_CAPABILITIES=graphics,compute,utility \
    XDG_CACHE_HOME=/tmp/.cache \
    __GL_SHADER_DISK_CACHE_PATH=/tmp/.cache/nvidia
USER rad
WORKDIR /var/cache/rad
EXPOSE 7001
# SIGTERM: finish (or, after --drain-seconds, hand back) the tasks in hand, exit 0.
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/rad-baker", "serve"]
CMD ["--cache-dir", "/var/cache/rad", "--health-listen", "0.0.0.0:7001", "--log-format", "json"]
