# pedplan HTTP service: the image of the repository's Dockerfile.
# Apply with `kubectl apply -k deploy/k8s/`; validated by `make lint-k8s`.
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: pedplan
  labels:
    app.kubernetes.io/name: pedplan
spec:
  replicas: 2
  revisionHistoryLimit: 5
  selector:
    matchLabels:
      app.kubernetes.io/name: pedplan
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 1
      maxUnavailable: 0
  template:
    metadata:
      labels:
        app.kubernetes.io/name: pedplan
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "8080"
        prometheus.io/path: /metrics
    spec:
      # SIGTERM starts a graceful shutdown that finishes in-flight requests;
      # the request timeout (30 s) bounds how long that can take.
      terminationGracePeriodSeconds: 40
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        # The mounted key file (mode 0440) is readable through this group.
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: pedplan
          image: pedplan:0.1.0
          imagePullPolicy: IfNotPresent
          args: ["serve", "--addr", "0.0.0.0:8080"]
          ports:
            - name: http
              containerPort: 8080
              protocol: TCP
          env:
            - name: PEDPLAN_LOG_FORMAT
              value: json
            - name: PEDPLAN_REQUEST_TIMEOUT
              value: 30s
            - name: PEDPLAN_SESSIONS
              value: "2"
            # Every /v1 request needs one of these keys (secret.yaml).
            - name: PEDPLAN_API_KEYS_FILE
              value: /etc/pedplan/api-keys/keys
            - name: RUST_LOG
              value: info
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            initialDelaySeconds: 2
            periodSeconds: 5
            timeoutSeconds: 2
            failureThreshold: 3
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            initialDelaySeconds: 5
            periodSeconds: 10
            timeoutSeconds: 2
            failureThreshold: 3
          lifecycle:
            # Give the Service time to stop routing here before SIGTERM.
            preStop:
              sleep:
                seconds: 5
          resources:
            requests:
              cpu: 500m
              memory: 128Mi
            limits:
              cpu: "2"
              memory: 512Mi
          volumeMounts:
            - name: api-keys
              mountPath: /etc/pedplan/api-keys
              readOnly: true
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
      volumes:
        - name: api-keys
          secret:
            secretName: pedplan-api-keys
            defaultMode: 0440
