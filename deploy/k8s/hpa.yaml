# Scales pedplan on CPU: planning is CPU-bound and the pods hold no state.
---
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: pedplan
  labels:
    app.kubernetes.io/name: pedplan
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: pedplan
  minReplicas: 2
  maxReplicas: 10
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 300
