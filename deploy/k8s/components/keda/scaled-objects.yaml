# Bakers: one per 4 gather tasks queued or leased (a pass of a scene cut into ~256-texel tasks);
# tracers: one per 16 image tiles. rad_tasks counts the tasks of unfinished jobs
# (docs/service.md, "Metrics"). Scaling down waits 5 minutes of low queue: radiosity passes
# come in bursts, and a stopped worker's drain time is 60 s.
apiVersion: keda.sh/v1alpha1
kind: ScaledObject
metadata:
  name: rad-baker
spec:
  scaleTargetRef:
    name: rad-baker
  minReplicaCount: 1
  maxReplicaCount: 16
  pollingInterval: 15
  cooldownPeriod: 300
  advanced:
    horizontalPodAutoscalerConfig:
      behavior:
        scaleDown:
          stabilizationWindowSeconds: 300
          policies:
            - {type: Pods, value: 2, periodSeconds: 60}
  triggers:
    - type: prometheus
      metadata:
        serverAddress: http://prometheus-server.monitoring.svc:80
        query: sum(rad_tasks{kind="gather"})
        threshold: "4"
        activationThreshold: "1"
---
apiVersion: keda.sh/v1alpha1
kind: ScaledObject
metadata:
  name: rad-tracer
spec:
  scaleTargetRef:
    name: rad-tracer
  minReplicaCount: 1
  maxReplicaCount: 16
  pollingInterval: 15
  cooldownPeriod: 300
  advanced:
    horizontalPodAutoscalerConfig:
      behavior:
        scaleDown:
          stabilizationWindowSeconds: 300
          policies:
            - {type: Pods, value: 2, periodSeconds: 60}
  triggers:
    - type: prometheus
      metadata:
        serverAddress: http://prometheus-server.monitoring.svc:80
        query: sum(rad_tasks{kind="trace_tile"})
        threshold: "16"
        activationThreshold: "1"
