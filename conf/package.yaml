# Entry config of src/package.py: a trained agent as a Hugging Face model folder (docs/guide/sharing.md).
#   python src/package.py run=outputs/2026-12-20/10-31-07
#   python src/package.py pretrained=dqn_mountaincar push=<user>/rlpipe-dqn-mountaincar
defaults:
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled

run: null           # a run directory (a member of several: <run>/seed_<s>)
pretrained: null    # or a shipped agent (src/rlpipe/pretrained/<name>)
checkpoint: null    # null: the agent the run reports (trainer.final_policy: validated_policy.pt, best_policy.pt or
                    # the latest checkpoint); or latest, best, validated, a checkpoint file (as evaluate.py takes them)
episodes: 100       # the card's evaluation (eval.json): deterministic episodes, run by evaluate.py's code
seed: null          # episode i is seeded seed + i; null: the run's seed + 2 (its final evaluation's test episodes)
video: gif          # gif (small: shown in the card) | mp4 | none
video_episodes: 1
frame_step: 2       # the video keeps every n-th frame
downscale: 2        # and every n-th pixel of each
onnx: true          # also model.onnx (src/export.py, checked against the policy: onnx_check.json); needs the export extra
out: null           # the model folder; null: <run>/hub (pretrained: outputs/hub/<name>)
push: null          # a Hub repo id (<user>/<name>): upload the folder there (a token: `hf auth login` or HF_TOKEN)

hydra:
  run:
    dir: .
  output_subdir: null  # packaging writes nothing but the model folder
  job:
    chdir: false
