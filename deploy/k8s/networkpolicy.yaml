# Who may reach pedplan: pods of its own namespace (its clients) and the
# kubelet's probes (which come from the node, not from a pod, and so are
# not matched by pod selectors: the node network is admitted by CIDR; set
# it to your cluster's node range). Everything else is refused.
---
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: pedplan
  labels:
    app.kubernetes.io/name: pedplan
spec:
  podSelector:
    matchLabels:
      app.kubernetes.io/name: pedplan
  policyTypes:
    - Ingress
  ingress:
    - from:
        - podSelector: {}
      ports:
        - port: http
          protocol: TCP
    - from:
        - ipBlock:
            cidr: 10.0.0.0/8
      ports:
        - port: http
          protocol: TCP
