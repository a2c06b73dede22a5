# metrics.csv alone (every run writes it; rlpipe/schema.py's LoggerConfig holds the defaults).
defaults:
  - logger_schema
  - _self_
