#!/usr/bin/env bash
# Writes the two service tokens, client.token and worker.token (32 random bytes, hex, mode
# 0644 in a 0700 directory), into DIR unless they exist. The compose file mounts them as
# secrets; deploy/k8s/README.md turns them into the Kubernetes Secret.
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
    # 0644: the containers' user (uid 10001) reads it through the bind mount.
    chmod 0644 "$f"
    echo "make-tokens.sh: wrote $f"
  fi
done
