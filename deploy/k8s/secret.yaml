# The access keys of pedplan (docs/model.md §11.6), mounted read-only at
# /etc/pedplan/api-keys by deployment.yaml. A PLACEHOLDER: never commit a real
# key. Create the real Secret out of band, e.g.
#   kubectl create secret generic pedplan-api-keys \
#     --from-file=keys=./api-keys.txt --dry-run=client -o yaml \
#     | kubectl apply -f -
# One key a line; blank lines and lines starting with # are ignored. The
# server refuses to start while the file holds no key, so a deployment with
# this placeholder fails fast instead of running unprotected.
---
apiVersion: v1
kind: Secret
metadata:
  name: pedplan-api-keys
  labels:
    app.kubernetes.io/name: pedplan
type: Opaque
stringData:
  keys: |
    # placeholder: replace this Secret with your keys, one a line
