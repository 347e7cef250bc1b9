# GPU cluster: bakers on NVIDIA GPUs (one each), tracers on CPU nodes, autoscaling on queue
# depth. Needs the NVIDIA device plugin (or GPU operator) with the container toolkit, KEDA and
# Prometheus.
#   kubectl apply -k deploy/k8s/overlays/gpu
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - ../../base
components:
  - ../../components/keda
patches:
  - path: baker-gpu.yaml
