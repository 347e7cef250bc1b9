# Bakers on NVIDIA GPUs. The image's libEGL (glvnd) dispatches to libEGL_nvidia, which the
# NVIDIA container toolkit mounts from the host driver when NVIDIA_DRIVER_CAPABILITIES includes
# "graphics". Only NVIDIA's EGL vendor is loaded, so a node without a working driver fails the
# baker at start ("no OpenGL 4.5 context: EGL: no devices", exit 3, CrashLoopBackOff) instead
# of falling back to llvmpipe; --gpu=0 picks the pod's GPU through EGL_EXT_platform_device.
# Jobs record the renderer ("GL_RENDERER / GL_VERSION") and keep one kind of baker per bake.
# NVIDIA_VISIBLE_DEVICES is left to the device plugin (it names the pod's GPU; setting it
# here could expose every GPU of the node). If your cluster needs a RuntimeClass for the
# toolkit (e.g. "nvidia"), add `runtimeClassName` to the pod spec here.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: rad-baker
spec:
  template:
    spec:
      nodeSelector:
        nvidia.com/gpu.present: "true"
      tolerations:
        - {key: nvidia.com/gpu, operator: Exists, effect: NoSchedule}
      containers:
        - name: baker
          args:
            - --server=rad-server:7000
            - --token-file=/etc/rad/tokens/worker-token
            - --tls-ca=/etc/rad/tokens/tls-cert
            - --cache-dir=/var/cache/rad
            - --cache-bytes=4294967296
            - --health-listen=0.0.0.0:7001
            - --drain-seconds=60
            - --log-format=json
            - --gpu=0
          env:
            - {name: NVIDIA_DRIVER_CAPABILITIES, value: "graphics,compute,utility"}
            - {name: __EGL_VENDOR_LIBRARY_FILENAMES, value: /usr/share/glvnd/egl_vendor.d/10_nvidia.json}
          resources:
            requests: {cpu: "2", memory: 4Gi, nvidia.com/gpu: "1"}
            limits: {memory: 16Gi, nvidia.com/gpu: "1"}
