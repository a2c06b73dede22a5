# Entry config of src/export.py: a trained policy as an ONNX file or a torch.export program.
#   python src/export.py pretrained=dqn_mountaincar format=onnx
#   python src/export.py run=outputs/<run> member=1 format=pt2
defaults:
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled

run: null           # a run directory (a one-seed run, or several members' with member=) or a model folder
pretrained: null    # or a shipped agent (src/rlpipe/pretrained/)
member: null        # a several-seed run: one member by its seed (run=<run>/seed_<s> alike), or all: [members, batch, ...]
checkpoint: latest  # latest | best | validated | a checkpoint file (as src/evaluate.py takes it)
format: onnx        # onnx (torch.onnx.export, dynamo, opset 18) | pt2 (torch.export.save) | aoti (AOTInductor package)
out: null           # where model.<format> and check.json go; null: <run>/export/<format> (pretrained: outputs/export/<name>/export/<format>)
overwrite: false    # write into an out that exists and is not empty

hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
