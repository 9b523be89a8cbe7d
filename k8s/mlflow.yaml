# MLflow tracking server the Ray jobs log to: runs in sqlite on a PersistentVolumeClaim,
# artifacts served by the server itself (--serve-artifacts), so jobs need only the HTTP URI
# (MLFLOW_TRACKING_URI in config.yaml) and no shared volume.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: mlflow-data
  labels:
    app.kubernetes.io/name: mlflow
    app.kubernetes.io/part-of: gustwind
spec:
  accessModes: ["ReadWriteOnce"]
  resources:
    requests:
      storage: 20Gi
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: mlflow
  labels:
    app.kubernetes.io/name: mlflow
    app.kubernetes.io/part-of: gustwind
spec:
  replicas: 1
  # sqlite on a ReadWriteOnce volume takes one writer: replace, never run two side by side.
  strategy:
    type: Recreate
  selector:
    matchLabels:
      app.kubernetes.io/name: mlflow
  template:
    metadata:
      labels:
        app.kubernetes.io/name: mlflow
        app.kubernetes.io/part-of: gustwind
    spec:
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 1000
        runAsGroup: 1000
        fsGroup: 1000
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: mlflow
          # The project image (Dockerfile) has mlflow installed; one image for every pod.
          image: gustwind:0.1.0
          imagePullPolicy: IfNotPresent
          command: ["mlflow", "server"]
          args:
            # In a pod the server must listen on the pod address; the Service is its only door.
            - --host=0.0.0.0
            - --port=5000
            - --workers=2
            - --backend-store-uri=sqlite:////mlflow/mlflow.db
            - --serve-artifacts
            - --artifacts-destination=/mlflow/artifacts
            # Host headers the in-cluster clients send (MLflow 3 rejects other names).
            - --allowed-hosts=mlflow:*,mlflow.gustwind:*,mlflow.gustwind.svc:*,mlflow.gustwind.svc.cluster.local:*,localhost:*
          ports:
            - name: http
              containerPort: 5000
              protocol: TCP
          readinessProbe:
            httpGet:
              path: /health
              port: http
            initialDelaySeconds: 5
            periodSeconds: 10
          livenessProbe:
            httpGet:
              path: /health
              port: http
            initialDelaySeconds: 30
            periodSeconds: 20
          resources:
            requests:
              cpu: 500m
              memory: 1Gi
            limits:
              cpu: "2"
              memory: 2Gi
          securityContext:
            allowPrivilegeEscalation: false
            privileged: false
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: data
              mountPath: /mlflow
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: mlflow-data
        - name: tmp
          emptyDir: {}
---
apiVersion: v1
kind: Service
metadata:
  name: mlflow
  labels:
    app.kubernetes.io/name: mlflow
    app.kubernetes.io/part-of: gustwind
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: mlflow
  ports:
    - name: http
      port: 5000
      targetPort: http
      protocol: TCP
