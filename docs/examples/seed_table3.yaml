# The seed paper's Table 3 experiment column as calibration targets (docs/calibration.md).
scene: drawdown
scene_options: {}
parameters:
  mu_r: {min: 0.0, max: 0.002, resolution: 0.0001}
  mu_s: {min: 0.3, max: 1.0, resolution: 0.05}
targets:
  beta_dd_deg: {mean: 28.5, std: 1.0}
  phi_dd_deg: {mean: 35.5, std: 1.1}
  m_dd_kg: {mean: 57.1, std: 0.4, weight: 1.0}
  mdot_dd_kg_s: {mean: 3.5, std: 0.5}
budget: 24
replicates: 2
seed: 3
executor: {kind: local, workers: 2}
strategy: gp
