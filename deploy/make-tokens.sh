#!/usr/bin/env bash
# Writes what a deployment's server and workers share into DIR, unless already there:
#   client.token, worker.token  the service tokens (32 random bytes, hex)
#   tls.crt, tls.key            rad-server's TLS certificate and key (self-signed ECDSA P-256,
#                               10 years): the workers and `rad` verify the server with
#                               `--tls-ca tls.crt`. Names: server (compose), rad-server and
#                               rad-server.rad[.svc[.cluster.local]] (Kubernetes, namespace
#                               rad), localhost, 127.0.0.1 and ::1; more with RAD_TLS_NAMES
#                               (comma-separated DNS names) when the server is reached by
#                               another name.
# Files are mode 0644 in a 0700 directory: the containers' user (uid 10001) reads them through
# the bind mount. The compose file mounts them as secrets; deploy/k8s/base turns them into the
# Kubernetes Secret. Delete tls.crt and tls.key and run again to make a new certificate.
#   deploy/make-tokens.sh DIR
set -euo pipefail
dir=${1:?usage: make-tokens.sh DIR}
mkdir -p "$dir"
chmod 0700 "$dir"
for name in client worker; do
  f="$dir/$name.token"
  if [ ! -s "$f" ]; then
    od -An -N32 -tx1 /dev/urandom | tr -d ' \n' >"$f"
    echo >>"$f"
    chmod 0644 "$f"
    echo "make-tokens.sh: wrote $f"
  fi
done
if [ ! -s "$dir/tls.crt" ] || [ ! -s "$dir/tls.key" ]; then
  command -v openssl >/dev/null || { echo "make-tokens.sh: openssl is missing (apt-get install openssl)" >&2; exit 1; }
  san="DNS:server,DNS:rad-server,DNS:rad-server.rad,DNS:rad-server.rad.svc"
  san="$san,DNS:rad-server.rad.svc.cluster.local,DNS:localhost,IP:127.0.0.1,IP:::1"
  names=${RAD_TLS_NAMES:-}
  for n in ${names//,/ }; do san="$san,DNS:$n"; done
  openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 3650 \
    -subj "/CN=rad-server" -addext "subjectAltName=$san" \
    -addext "basicConstraints=critical,CA:TRUE" \
    -keyout "$dir/tls.key.tmp" -out "$dir/tls.crt.tmp" 2>/dev/null
  chmod 0644 "$dir/tls.key.tmp" "$dir/tls.crt.tmp"
  mv "$dir/tls.key.tmp" "$dir/tls.key"
  mv "$dir/tls.crt.tmp" "$dir/tls.crt"
  echo "make-tokens.sh: wrote $dir/tls.crt and $dir/tls.key ($san)"
fi
