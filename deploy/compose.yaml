# One host: rad-server with a data volume, bakers and tracers (podman-compose 1.0.3 or
# docker compose). Images come from deploy/images.sh; tokens and the server's TLS certificate
# from deploy/make-tokens.sh. The gRPC API is TLS: workers and `rad` verify the server with
# --tls-ca secrets/tls.crt.
#
#   deploy/images.sh && deploy/make-tokens.sh deploy/secrets
#   cd deploy && podman-compose up -d
#   RAD_BAKERS=4 podman-compose up -d baker        # scale the bakers up (down: see README)
#   rad submit ... --server 127.0.0.1:7000 --token-file deploy/secrets/client.token \
#     --tls-ca deploy/secrets/tls.crt
#   podman-compose down -t 60                       # -t: the workers' drain time (+ margin)
#
# Variables (environment or deploy/.env):
#   RAD_TAG          image tag (default latest)
#   RAD_BAKERS       baker containers (default 2)     RAD_TRACERS  tracer containers (default 1)
#   RAD_PORT         host port of the gRPC API on 127.0.0.1 (default 7000)
#   RAD_METRICS_PORT host port of /metrics on 127.0.0.1 (default 9100)
#   RAD_SECRETS_DIR  directory holding client.token, worker.token, tls.crt, tls.key
#                    (default ./secrets)
#   RAD_TRACER_CPUS  CPU limit of each tracer container (default 2): its tiles computed at once
version: "3.8"

services:
  server:
    image: localhost/rad-server:${RAD_TAG:-latest}
    command: ["--listen", "0.0.0.0:7000", "--data", "/var/lib/rad",
              "--client-token-file", "/run/secrets/client-token",
              "--worker-token-file", "/run/secrets/worker-token",
              "--tls-cert", "/run/secrets/tls-cert", "--tls-key", "/run/secrets/tls-key",
              "--metrics", "0.0.0.0:9100", "--log-format", "json"]
    ports:
      - "127.0.0.1:${RAD_PORT:-7000}:7000"
      - "127.0.0.1:${RAD_METRICS_PORT:-9100}:9100"
    volumes:
      - rad-data:/var/lib/rad
    secrets:
      - client-token
      - worker-token
      - tls-cert
      - tls-key
    stop_signal: SIGTERM
    restart: unless-stopped

  baker:
    image: localhost/rad-baker:${RAD_TAG:-latest}
    # Reconnects with backoff until the server answers, so start order does not matter.
    command: ["--server", "server:7000", "--token-file", "/run/secrets/worker-token",
              "--tls-ca", "/run/secrets/tls-cert",
              "--cache-dir", "/var/cache/rad", "--drain-seconds", "30", "--log-format", "json"]
    depends_on: [server]
    secrets:
      - worker-token
      - tls-cert
    deploy:
      replicas: ${RAD_BAKERS:-2}
    stop_signal: SIGTERM
    restart: unless-stopped

  tracer:
    image: localhost/rad-tracer:${RAD_TAG:-latest}
    command: ["--server", "server:7000", "--token-file", "/run/secrets/worker-token",
              "--tls-ca", "/run/secrets/tls-cert",
              "--cache-dir", "/var/cache/rad", "--drain-seconds", "30", "--log-format", "json"]
    # The tracer computes one tile per core of its CPU limit (cgroup quota, rounded up).
    cpus: ${RAD_TRACER_CPUS:-2}
    depends_on: [server]
    secrets:
      - worker-token
      - tls-cert
    deploy:
      replicas: ${RAD_TRACERS:-1}
    stop_signal: SIGTERM
    restart: unless-stopped

volumes:
  rad-data: {}

secrets:
  client-token:
    file: ${RAD_SECRETS_DIR:-./secrets}/client.token
  worker-token:
    file: ${RAD_SECRETS_DIR:-./secrets}/worker.token
  tls-cert:
    file: ${RAD_SECRETS_DIR:-./secrets}/tls.crt
  tls-key:
    file: ${RAD_SECRETS_DIR:-./secrets}/tls.key
