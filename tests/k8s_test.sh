#!/usr/bin/env bash
# deploy/k8s offline: the base, both overlays and the base with components/hpa are rendered;
# every object is checked against the Kubernetes/KEDA schemas, for unknown
# fields, and against the project's contracts (deploy/k8s/validate/validate.mjs, with the real
# binaries' --help and a real rad-server's /metrics). Then 19 broken copies (a wrong type, an
# unknown field, a misspelt option, a short grace period, a wrong health service, metrics that
# do not exist, a GPU baker without a GPU, a missing Secret key, two autoscalers, ...) must
# each be rejected with the right message.
# Rendering: deploy/k8s/validate/render.mjs (node), the kustomize features the manifests use;
# where a kubectl with kustomize >= 4 (components) is installed, also `kubectl kustomize`, and
# the two renderings must agree (Debian 12 has only kubectl 1.20, so `make deps` does not
# install one, and the test does not need it).
# Usage: k8s_test.sh BUILD_BIN_DIR SOURCE_DIR       Fails without node/npm/curl (make deps).
set -u
bin="$1"
src="$2"
for tool in node npm curl; do
  command -v "$tool" >/dev/null || { echo "FAIL: $tool is not installed (make deps installs it)"; exit 1; }
done
kubectl_ok=0
if command -v kubectl >/dev/null; then
  kv=$(kubectl version --client 2>/dev/null | sed -n 's/^Kustomize Version: v\([0-9]*\)\..*/\1/p')
  [ -n "$kv" ] && [ "$kv" -ge 4 ] && kubectl_ok=1
fi
[ $kubectl_ok = 1 ] || echo "note: no kubectl with kustomize >= 4 here: rendering with render.mjs only"
tmp=$(mktemp -d)
server_pid=""
cleanup() {
  [ -n "$server_pid" ] && kill "$server_pid" 2>/dev/null
  wait 2>/dev/null
  rm -rf "$tmp"
}
trap cleanup EXIT
fail=0
. "$(dirname "$0")/cli_lib.sh"

# The validator's packages (pinned in package-lock.json), once per checkout.
val="$src/deploy/k8s/validate"
if [ ! -d "$val/node_modules" ] || [ "$val/package-lock.json" -nt "$val/node_modules" ]; then
  (cd "$val" && npm ci --no-audit --no-fund --loglevel=error) || { echo "FAIL: npm ci in $val"; exit 1; }
  touch "$val/node_modules"
fi

# Render from a copy with throwaway tokens (the real ones are never in the tree).
cp -r "$src/deploy/k8s" "$tmp/k8s"
rm -rf "$tmp/k8s/validate" "$tmp/k8s/base/secrets"
"$src/deploy/make-tokens.sh" "$tmp/k8s/base/secrets" >/dev/null
# components/hpa is for an overlay of the user's own: render it on the base here.
mkdir -p "$tmp/k8s/overlays/hpa"
printf 'apiVersion: kustomize.config.k8s.io/v1beta1\nkind: Kustomization\nresources: [../../base]\ncomponents: [../../components/hpa]\n' \
  >"$tmp/k8s/overlays/hpa/kustomization.yaml"
render() { node "$val/render.mjs" "$@"; }
for set in base overlays/cpu overlays/gpu overlays/hpa; do
  name=$(basename "$set")
  check "render $set" bash -c "node '$val/render.mjs' '$tmp/k8s/$set' > '$tmp/$name.yaml'"
  if [ $kubectl_ok = 1 ]; then
    check "kubectl kustomize $set" bash -c "kubectl kustomize '$tmp/k8s/$set' > '$tmp/$name.kubectl.yaml'"
    check "render.mjs and kubectl kustomize agree on $set" render --compare "$tmp/$name.kubectl.yaml" "$tmp/$name.yaml"
  fi
done
rm -rf "$tmp/k8s/base/secrets"
render "$tmp/k8s/base" >"$tmp/nosecrets.out" 2>&1
rc=$?
check "without the token files rendering fails, naming the file" bash -c "[ $rc != 0 ] && grep -q 'client.token' '$tmp/nosecrets.out'"
if [ $kubectl_ok = 1 ]; then
  kubectl kustomize "$tmp/k8s/base" >"$tmp/nosecrets.out" 2>&1
  rc=$?
  check "without the token files kubectl kustomize fails, naming the file" bash -c "[ $rc != 0 ] && grep -q 'client.token' '$tmp/nosecrets.out'"
fi

# What rad-server really exports.
"$bin/rad-server" --listen 127.0.0.1:0 --data "$tmp/data" --metrics 127.0.0.1:0 >"$tmp/server.log" 2>&1 &
server_pid=$!
for _ in $(seq 1 100); do grep -q 'event=metrics address=' "$tmp/server.log" && break; sleep 0.05; done
metrics=$(metrics_address "$tmp/server.log")
curl -sf "http://$metrics/metrics" >"$tmp/metrics.txt"
kill "$server_pid"
wait "$server_pid" 2>/dev/null
server_pid=""

validate() { node "$val/validate.mjs" --bin "$bin" --metrics "$tmp/metrics.txt" "$@"; }
check "base, cpu, gpu and base+hpa manifests: schemas, fields and contracts" \
  validate base="$tmp/base.yaml" cpu="$tmp/cpu.yaml" gpu="$tmp/gpu.yaml" hpa="$tmp/hpa.yaml"

# Each broken copy must fail, naming the problem (one validator run for all of them; a set's
# lines start with its name). The sed must change the file (of the gpu set unless named).
sets=()
names=()
expects=()
whats=()
broken() {  # broken DESCRIPTION SED_SCRIPT EXPECTED_MESSAGE [SOURCE_SET (default gpu)]
  local n=${#sets[@]} from="$tmp/${4:-gpu}.yaml"
  sed -e "$2" "$from" >"$tmp/broken$n.yaml"
  if cmp -s "$from" "$tmp/broken$n.yaml"; then
    echo "FAIL: $1: the edit '$2' changed nothing"
    fail=1
  fi
  names+=("${4:-gpu}-broken$n")
  sets+=("${4:-gpu}-broken$n=$tmp/broken$n.yaml")
  whats+=("$1")
  expects+=("$3")
}
broken "replicas as a word" '0,/replicas: 1/s//replicas: one/' "must be integer"
broken "an unknown field (readinessprobe)" '0,/readinessProbe:/s//readinessprobe:/' "'\"readinessprobe\"' does not exist"
broken "an option the worker does not have" '0,/--drain-seconds=60/s//--drain-second=60/' "has no option --drain-second"
broken "an argument naming an undefined variable" '0,/--drain-seconds=60/s//--drain-seconds=$(DRAIN)/' "refers to undefined env DRAIN"
broken "a grace period shorter than the drain" 's/terminationGracePeriodSeconds: 75/terminationGracePeriodSeconds: 30/' "pods are killed before"
broken "readiness on the wrong health service" '0,/service: radiosity.v1.Worker/s//service: radiosity.v1.Workers/' 'expected "radiosity.v1.Worker"'
broken "liveness on another port" '0,/port: 7001/s//port: 7002/' "the health service listens on 7001"
broken "a worker that does not verify the TLS server" '0,/--tls-ca=/{/--tls-ca=/d}' "the worker needs --tls-ca"
broken "a worker sending its token in plaintext" '0,/--tls-ca=\/etc\/rad\/tokens\/tls-cert/s//--insecure/' "--insecure although rad-server serves TLS"
broken "the server's probe on another path" '0,/path: \/healthz/s//path: \/health/' "rad-server answers /healthz"
broken "a TLS key file the Secret lacks" 's/--tls-key=\/etc\/rad\/tokens\/tls-key/--tls-key=\/etc\/rad\/tokens\/tls_key/' "no key for it in Secret"
broken "autoscaling on a metric that does not exist" 's/sum(rad_tasks{kind="gather"})/sum(rad_task{kind="gather"})/' "rad_task, which rad-server does not export"
broken "autoscaling on a stage that does not exist" 's/kind="gather"/kind="gathers"/' 'never exports'
broken "a GPU baker without a GPU" '/nvidia.com\/gpu: "1"/d' "must limit nvidia.com/gpu"
broken "a token file from a key the Secret lacks" 's/key: worker-token/key: worker_token/' "no key for it in Secret"
broken "workers pointed at a port the Service lacks" 's/--server=rad-server:7000/--server=rad-server:7070/' "is not a Service port"
broken "an HPA on a stage that does not exist" 's/kind: trace_tile/kind: tile/' 'rad_tasks{kind="tile"}, which rad-server never exports' hpa
broken "an HPA on a metric that does not exist" '0,/name: rad_tasks/s//name: rad_queue/' "external metric rad_queue" hpa
# KEDA and plain HPAs together: two autoscalers on one Deployment (no edit needed).
mkdir -p "$tmp/k8s/overlays/both"
printf 'apiVersion: kustomize.config.k8s.io/v1beta1\nkind: Kustomization\nresources: [../../base]\ncomponents: [../../components/keda, ../../components/hpa]\n' \
  >"$tmp/k8s/overlays/both/kustomization.yaml"
"$src/deploy/make-tokens.sh" "$tmp/k8s/base/secrets" >/dev/null
render "$tmp/k8s/overlays/both" >"$tmp/both.yaml" 2>&1
names+=("both")
sets+=("both=$tmp/both.yaml")
whats+=("KEDA and an HPA on the same Deployment")
expects+=("is already scaled by")
validate "${sets[@]}" >"$tmp/broken.out" 2>&1
check "the validator fails on the broken copies" test $? = 1
for i in "${!sets[@]}"; do
  if grep "^${names[$i]}: " "$tmp/broken.out" | grep -q -- "${expects[$i]}"; then
    echo "ok: rejected: ${whats[$i]}"
  else
    echo "FAIL: not rejected as expected (${expects[$i]}): ${whats[$i]}"
    grep "^${names[$i]}: " "$tmp/broken.out"
    fail=1
  fi
done

[ "$fail" = 0 ] && echo "all k8s manifest checks passed"
exit "$fail"
