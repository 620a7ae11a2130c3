# mixlogic: stateless apart from its per-replica cache, so it scales out as replicas.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: mixlogic
  labels:
    app.kubernetes.io/name: mixlogic
spec:
  replicas: 2
  revisionHistoryLimit: 3
  selector:
    matchLabels:
      app.kubernetes.io/name: mixlogic
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxUnavailable: 0
      maxSurge: 1
  template:
    metadata:
      labels:
        app.kubernetes.io/name: mixlogic
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "8080"
        prometheus.io/path: /metrics
    spec:
      # The service drains in-flight requests on SIGTERM; give it time before SIGKILL.
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 65532
        runAsGroup: 65532
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: mixlogic
          image: mixlogic:0.1.0
          imagePullPolicy: IfNotPresent
          args: ["serve"]
          ports:
            - name: http
              containerPort: 8080
          env:
            - name: MIXLOGIC_ADDR
              value: "0.0.0.0:8080"
            - name: MIXLOGIC_LOG_FORMAT
              value: json
            # The cache is bounded in bytes well inside the memory limit below: with this
            # limit, five cold 10,000-point batches and one of 100,000 points left the
            # process at 242 MiB resident (README, Configuration).
            - name: MIXLOGIC_CACHE_MAX_BYTES
              value: "134217728"
            # Transparent huge pages stay off unless this is set: on nodes that are virtual
            # machines whose host takes free memory back, fresh huge pages made cold
            # batches up to twice as slow; where the host does not, "1" may pay (README,
            # Configuration).
            # - name: MIMALLOC_ALLOW_THP
            #   value: "1"
          resources:
            requests:
              cpu: 500m
              memory: 128Mi
            limits:
              cpu: "2"
              memory: 384Mi
          lifecycle:
            # Keep serving for a few seconds after the pod leaves the Service's endpoints, so
            # that load balancers stop sending before SIGTERM closes idle keep-alive
            # connections (the image has no shell: the native sleep action, Kubernetes 1.30+).
            preStop:
              sleep:
                seconds: 5
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            initialDelaySeconds: 5
            periodSeconds: 10
            failureThreshold: 3
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
