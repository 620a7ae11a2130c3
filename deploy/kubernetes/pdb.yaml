apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: mixlogic
spec:
  minAvailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: mixlogic
