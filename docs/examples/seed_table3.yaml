# The seed paper's Table 3 experiment column as calibration targets (docs/calibration.md), on the
# seed rig with the seed's convention: mu_r is a length in m (the torque cap mu_r F_N), the reading
# under which the seed's own simulated rows are reproduced best (docs/drawdown.md, "The seed's
# Table 3, explained"). 0.002 m is 0.29 of a 7 mm pellet's radius.
scene: drawdown
scene_options: {rig: seed, convention: seed}
parameters:
  mu_r: {min: 0.0, max: 0.002, resolution: 0.0001}
  mu_s: {min: 0.3, max: 1.0, resolution: 0.05}
targets:
  beta_dd_deg: {mean: 28.5, std: 1.0}
  phi_dd_deg: {mean: 35.5, std: 1.1}
  m_dd_kg: {mean: 57.1, std: 0.4, weight: 1.0}
  # The seed's "mass flow rate" of 3.5 kg/s cannot be a rate: 57 kg fall in about 2 s (about
  # 28 kg/s here, and Beverloo's law gives about 40 kg/s for this slot). Its simulated values
  # (3.1, 4.0, 4.5 for rows 3, 2, 1) match the mass of the falling stream in kg (3.1, 3.6, 4.6 here),
  # so that is the criterion it is compared with; mdot_dd_kg_s, the slope, is still reported.
  falling_mass_kg: {mean: 3.5, std: 0.5}
budget: 24
replicates: 2
seed: 3
executor: {kind: local, workers: 2}
strategy: gp
