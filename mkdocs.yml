# The documentation site: `mkdocs serve`, or `mkdocs build --strict` (CI). Needs the docs extra.
# Offline by design: no web fonts (font: false), no scripts or styles from a CDN; diagrams are SVG
# files in docs/diagrams/. Benchmark tables are generated: python benchmarks/tables.py.
site_name: rlpipe
site_description: A Hydra + TorchRL reinforcement-learning pipeline (DQN, A2C, PPO, SAC, TD3)
docs_dir: docs
use_directory_urls: false   # pages are plain .html files: the built site also reads from disk

theme:
  name: material
  font: false
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy

markdown_extensions:
  - tables
  - admonition
  - attr_list
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

plugins:
  - search

validation:
  anchors: warn   # a link to a missing heading fails `mkdocs build --strict`

nav:
  - Home: index.md
  - Algorithms:
      - DQN: algorithms/dqn.md
      - A2C: algorithms/a2c.md
      - PPO: algorithms/ppo.md
      - SAC: algorithms/sac.md
      - TD3: algorithms/td3.md
  - User guide:
      - Running and config: guide/running.md
      - What a run leaves behind: guide/outputs.md
      - Evaluate, watch, ship: guide/evaluate.md
      - "Share: a Hugging Face model folder": guide/sharing.md
      - "Deploy: ONNX and torch.export": guide/deploy.md
      - "Trackers: W&B and MLflow": guide/tracking.md
      - Resume and crashes: guide/resume.md
      - Many seeds in one process: guide/seeds.md
      - Environments and device: guide/envs.md
      - Add your own env: guide/custom-envs.md
      - "Scaling out: Ray, sweeps, searches": guide/scaling.md
      - "Transfer: init_from": guide/transfer.md
      - "Picking the run's agent": guide/final-policy.md
      - "Python API: notebooks": guide/python-api.md
  - Benchmarks: benchmarks.md
  - Implementation notes: implementation.md
  - Architecture: architecture.md
  - Tests: tests.md
