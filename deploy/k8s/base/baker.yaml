# rad-baker: radiosity gathers on headless OpenGL (here: Mesa llvmpipe on the CPU; the gpu
# overlay moves them to NVIDIA GPUs). Stateless: scale freely (the keda component does it on
# queue depth). A stopped pod finishes its task or hands it back after --drain-seconds.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: rad-baker
  labels: {app.kubernetes.io/name: rad-baker}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: rad-baker}
  template:
    metadata:
      labels: {app.kubernetes.io/name: rad-baker, app.kubernetes.io/component: worker}
    spec:
      # --drain-seconds (60) for the task in hand, plus 15 s to hand it back and exit.
      terminationGracePeriodSeconds: 75
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: baker
          image: rad-baker
          imagePullPolicy: IfNotPresent
          args:
            - --server=rad-server:7000
            - --token-file=/etc/rad/tokens/worker-token
            - --tls-ca=/etc/rad/tokens/tls-cert
            - --cache-dir=/var/cache/rad
            - --cache-bytes=4294967296
            - --health-listen=0.0.0.0:7001
            - --drain-seconds=60
            - --log-format=json
          ports:
            - {name: health, containerPort: 7001}
          # Liveness: "" serves while the process runs. Readiness: "radiosity.v1.Worker"
          # serves only while the worker holds a session with rad-server.
          livenessProbe:
            grpc: {port: 7001}
            periodSeconds: 10
            failureThreshold: 3
          readinessProbe:
            grpc: {port: 7001, service: radiosity.v1.Worker}
            periodSeconds: 5
          resources:
            requests: {cpu: "2", memory: 2Gi}
            limits: {memory: 8Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          volumeMounts:
            - {name: cache, mountPath: /var/cache/rad}
            - {name: tokens, mountPath: /etc/rad/tokens, readOnly: true}
            - {name: tmp, mountPath: /tmp}
      volumes:
        - name: cache
          emptyDir: {sizeLimit: 6Gi}
        - name: tmp
          emptyDir: {}
        - name: tokens
          secret:
            secretName: rad-tokens
            items: [{key: worker-token, path: worker-token}, {key: tls-cert, path: tls-cert}]
            defaultMode: 0440
