# CPU cluster: the base plus autoscaling on queue depth (needs KEDA and Prometheus).
#   kubectl apply -k deploy/k8s/overlays/cpu
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - ../../base
components:
  - ../../components/keda
