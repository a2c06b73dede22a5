# Entry config of src/plot.py: redraw training curves from metrics CSVs.
#   python src/plot.py run=outputs/2026-12-20/10-31-07          # one run: its training_curve.png
#   python src/plot.py run=outputs/multirun/2026-12-21/09-00-00 x=frames   # a sweep: one curve per run
defaults:
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled

run: ???        # a run directory, or a directory of runs (a sweep)
x: iteration    # iteration | frames (compare runs whose batches differ in size)
out: null       # the PNG; null: <run>/training_curve.png (a sweep: <run>/training_curves.png)

hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
