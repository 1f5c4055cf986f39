# Cluster-internal HTTP endpoint of pedplan (port 80 → container port 8080).
---
apiVersion: v1
kind: Service
metadata:
  name: pedplan
  labels:
    app.kubernetes.io/name: pedplan
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: pedplan
  ports:
    - name: http
      port: 80
      targetPort: http
      protocol: TCP
