# rad-server: one replica (its job store is SQLite on its own volume). Jobs survive a restart:
# the server resumes every unfinished job from the volume and workers reconnect by themselves.
apiVersion: v1
kind: Service
metadata:
  name: rad-server
  labels: {app.kubernetes.io/name: rad-server}
spec:
  selector: {app.kubernetes.io/name: rad-server}
  ports:
    - {name: grpc, port: 7000, targetPort: grpc, appProtocol: grpc}
    - {name: metrics, port: 9100, targetPort: metrics}
---
# The StatefulSet's governing Service (stable pod name rad-server-0.rad-server-headless).
apiVersion: v1
kind: Service
metadata:
  name: rad-server-headless
  labels: {app.kubernetes.io/name: rad-server}
spec:
  clusterIP: None
  selector: {app.kubernetes.io/name: rad-server}
  ports:
    - {name: grpc, port: 7000, targetPort: grpc}
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: rad-server
  labels: {app.kubernetes.io/name: rad-server}
spec:
  serviceName: rad-server-headless
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: rad-server}
  template:
    metadata:
      labels: {app.kubernetes.io/name: rad-server, app.kubernetes.io/component: server}
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9100"
        prometheus.io/path: /metrics
    spec:
      # --shutdown-grace-seconds (5) for open calls, plus the store's last commit.
      terminationGracePeriodSeconds: 15
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: server
          image: rad-server
          imagePullPolicy: IfNotPresent
          args:
            - --listen=0.0.0.0:7000
            - --data=/var/lib/rad
            - --client-token-file=/etc/rad/tokens/client-token
            - --worker-token-file=/etc/rad/tokens/worker-token
            - --tls-cert=/etc/rad/tokens/tls-cert
            - --tls-key=/etc/rad/tokens/tls-key
            - --metrics=0.0.0.0:9100
            - --shutdown-grace-seconds=5
            - --log-format=json
          ports:
            - {name: grpc, containerPort: 7000}
            - {name: metrics, containerPort: 9100}
          # GET /healthz on the metrics port (plain HTTP; kubelet's gRPC probes cannot speak
          # TLS): it answers once the gRPC API is serving, until the server stops.
          startupProbe:
            httpGet: {path: /healthz, port: metrics}
            periodSeconds: 2
            failureThreshold: 150
          livenessProbe:
            httpGet: {path: /healthz, port: metrics}
            periodSeconds: 10
            failureThreshold: 3
          readinessProbe:
            httpGet: {path: /healthz, port: metrics}
            periodSeconds: 5
          resources:
            requests: {cpu: 500m, memory: 512Mi}
            limits: {memory: 4Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          volumeMounts:
            - {name: data, mountPath: /var/lib/rad}
            - {name: tokens, mountPath: /etc/rad/tokens, readOnly: true}
            - {name: tmp, mountPath: /tmp}
      volumes:
        - name: tokens
          secret:
            secretName: rad-tokens
            defaultMode: 0440
        - name: tmp
          emptyDir: {}
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: [ReadWriteOnce]
        resources:
          requests: {storage: 50Gi}
