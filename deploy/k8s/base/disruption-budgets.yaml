# Voluntary disruptions (node drains, upgrades) take at most a quarter of the workers at a
# time; each evicted worker drains (finishes or hands back its tasks). The single rad-server
# has no budget on purpose: one that forbids its eviction would block every drain of its
# node, and a restart loses nothing (jobs resume from its volume).
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: rad-baker
spec:
  maxUnavailable: 25%
  selector:
    matchLabels: {app.kubernetes.io/name: rad-baker}
---
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: rad-tracer
spec:
  maxUnavailable: 25%
  selector:
    matchLabels: {app.kubernetes.io/name: rad-tracer}
