# rad-server: job queue, planner and blob store. Data (SQLite store + blobs) in /var/lib/rad:
# mount a volume there. Ports: 7000 gRPC (jobs, workers, blobs, health), 9100 HTTP metrics,
# 8080 the web UI when enabled (add `--http 0.0.0.0:8080 --tls-cert … --tls-key …` to the
# command: off loopback it needs the client token and TLS, docs/web.md).
# Tokens are read from files (mount them as secrets); see deploy/README.md.
ARG RUNTIME=localhost/rad-runtime:latest
FROM ${RUNTIME}
COPY bin/rad-server /usr/local/bin/rad-server
USER rad
WORKDIR /var/lib/rad
VOLUME /var/lib/rad
EXPOSE 7000 9100 8080
# rad-server handles SIGTERM itself (it runs as PID 1 here): stops accepting, ends streams, exits 0.
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/rad-server"]
CMD ["--listen", "0.0.0.0:7000", "--data", "/var/lib/rad", \
     "--client-token-file", "/run/secrets/client-token", \
     "--worker-token-file", "/run/secrets/worker-token", \
     "--metrics", "0.0.0.0:9100", "--log-format", "json"]
