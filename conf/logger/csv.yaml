# metrics.csv is always written; backend: a TorchRL logger to mirror it to (null: none).
backend: null
