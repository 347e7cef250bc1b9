# The same targets as components/keda: one baker per 4 gather tasks queued or leased, one tracer
# per 16 image tiles; scale-down after 5 minutes of low queue, 2 pods a minute at most.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: rad-baker
spec:
  scaleTargetRef: {apiVersion: apps/v1, kind: Deployment, name: rad-baker}
  minReplicas: 1
  maxReplicas: 16
  metrics:
    - type: External
      external:
        metric:
          name: rad_tasks
          selector:
            matchLabels: {kind: gather}
        target: {type: AverageValue, averageValue: "4"}
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 300
      policies:
        - {type: Pods, value: 2, periodSeconds: 60}
---
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: rad-tracer
spec:
  scaleTargetRef: {apiVersion: apps/v1, kind: Deployment, name: rad-tracer}
  minReplicas: 1
  maxReplicas: 16
  metrics:
    - type: External
      external:
        metric:
          name: rad_tasks
          selector:
            matchLabels: {kind: trace_tile}
        target: {type: AverageValue, averageValue: "16"}
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 300
      policies:
        - {type: Pods, value: 2, periodSeconds: 60}
