# metrics.csv plus an MLflow run per member, children of one parent run per run directory
# (rlpipe/trackers.py). The store is sqlite (MLflow 3 has no file store): look with
#   mlflow ui --backend-store-uri sqlite:///outputs/mlflow.db
defaults:
  - logger_schema
  - _self_

name: mlflow
requires: mlflow
backend:
  _target_: rlpipe.trackers.MlflowLogger
  tracking_uri: ${oc.env:MLFLOW_TRACKING_URI,sqlite:///outputs/mlflow.db}
  experiment: rlpipe
  group: null
  id: null
