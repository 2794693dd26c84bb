# The variant study behind claims C1, C3 and C5 (docs/model.md, The paper's claims): the
# paper's study (configs/paper.yaml) for the three layouts and two costs those claims
# compare, with the hip damping ratio referred to the hip motor's reflected inertia
# (b_alpha = 2 zeta_alpha sqrt(k_alpha j_rotor / ubar_alpha^2)) instead of MODEL.md's leg
# inertia: the paper does not say which inertia its damping ratios refer to.
#   monoped-opt study configs/claims.yaml
#   monoped-opt compare results/paper results/paper-hip-rotor
model:
  damping: {hip: rotor_inertia}
study:
  velocities: {start: 0.025, stop: 1.825, step: 0.1}
  configurations: [PEA/PEA, PEA/SEA, SEA/SEA]
  costs: [positive_motor_work, electrical_losses]
  output: results/paper-hip-rotor
  workers: null
  give_up_after: 3
  start_velocity: 1.025
