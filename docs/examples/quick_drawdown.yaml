# A calibration of the quick draw-down scene (scale 0.4, about 1.5 min a run on two cores).
# The targets are what the quick scene gives at (mu_r, mu_s) = (0.0010, 0.70), seed 11, with the
# seed's lab scatter: see docs/results/calibration_recovery.md. Not the lab's numbers: the quick
# scene's boxes are smaller, so its masses are too.
scene: drawdown
scene_options: {quick: true, convention: per-radius}   # the targets were made with mu_r per radius
parameters:
  mu_r: {min: 0.0, max: 0.002, resolution: 0.0001}
  mu_s: {min: 0.3, max: 1.0, resolution: 0.05}
targets:
  beta_dd_deg: {mean: 10.51, std: 1.0}
  phi_dd_deg: {mean: 22.0, std: 1.1}
  m_dd_kg: {mean: 19.37, std: 0.136}
  mdot_dd_kg_s: {mean: 37.76, std: 5.39}
budget: 15
replicates: 2
seed: 11
executor: {kind: local, workers: 2}
