# Autoscaling of the workers on the server's queue depth, with KEDA (keda.sh) and Prometheus
# scraping rad-server's /metrics (the pod carries prometheus.io annotations). KEDA creates and
# drives the HorizontalPodAutoscalers. Set serverAddress to your Prometheus (patch below or
# edit scaled-objects.yaml).
apiVersion: kustomize.config.k8s.io/v1alpha1
kind: Component
resources:
  - scaled-objects.yaml
