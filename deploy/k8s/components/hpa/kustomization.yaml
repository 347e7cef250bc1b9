# Autoscaling of the workers on the server's queue depth with plain HorizontalPodAutoscalers
# (autoscaling/v2, External metrics), for clusters without KEDA. Needs Prometheus scraping
# rad-server and prometheus-adapter serving `rad_tasks` as an external metric, with this rule
# in the adapter's configuration (Helm value `rules.external`):
#
#   - seriesQuery: 'rad_tasks'
#     resources: {namespaced: false}
#     metricsQuery: 'sum(<<.Series>>{<<.LabelMatchers>>}) by (kind)'
#
# Use this component or components/keda, not both (two autoscalers would fight).
apiVersion: kustomize.config.k8s.io/v1alpha1
kind: Component
resources:
  - autoscalers.yaml
