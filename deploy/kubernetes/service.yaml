apiVersion: v1
kind: Service
metadata:
  name: mixlogic
  labels:
    app.kubernetes.io/name: mixlogic
spec:
  selector:
    app.kubernetes.io/name: mixlogic
  ports:
    - name: http
      port: 80
      targetPort: http
