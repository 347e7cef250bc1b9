# rad-tracer serve: ray-traced image tiles on the CPU (every core unless --parallel/threads say).
ARG RUNTIME=localhost/rad-runtime:latest
FROM ${RUNTIME}
COPY bin/rad-tracer /usr/local/bin/rad-tracer
USER rad
WORKDIR /var/cache/rad
EXPOSE 7001
# SIGTERM: finish (or, after --drain-seconds, hand back) the tasks in hand, exit 0.
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/rad-tracer", "serve"]
CMD ["--cache-dir", "/var/cache/rad", "--health-listen", "0.0.0.0:7001", "--log-format", "json"]
