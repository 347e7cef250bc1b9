# rad on Kubernetes, CPU only: rad-server (StatefulSet + volume + Services), rad-baker and
# rad-tracer (Deployments), disruption budgets, the token Secret. overlays/cpu and overlays/gpu
# add autoscaling on queue depth (KEDA); overlays/gpu puts the bakers on NVIDIA GPUs.
# Before the first build: deploy/make-tokens.sh deploy/k8s/base/secrets  (see ../README.md)
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: rad
labels:
  - pairs:
      app.kubernetes.io/part-of: rad
    includeSelectors: false
resources:
  - namespace.yaml
  - server.yaml
  - baker.yaml
  - tracer.yaml
  - disruption-budgets.yaml
# The tokens: client.token for `rad`, worker.token for the workers (first line, >= 16
# characters); tls.crt and tls.key: rad-server's TLS certificate, which the workers (and `rad`)
# verify it with. The name gets a content hash, so rotating a token or the certificate rolls
# every pod.
secretGenerator:
  - name: rad-tokens
    files:
      - client-token=secrets/client.token
      - worker-token=secrets/worker.token
      - tls-cert=secrets/tls.crt
      - tls-key=secrets/tls.key
# Where the images are: replace with your registry (kustomize edit set image ...).
images:
  - name: rad-server
    newName: localhost/rad-server
    newTag: latest
  - name: rad-baker
    newName: localhost/rad-baker
    newTag: latest
  - name: rad-tracer
    newName: localhost/rad-tracer
    newTag: latest
