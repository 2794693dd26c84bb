# The variant studies behind the paper's claims C1-C3 and C5 (results/paper/README.md,
# Claims): configs/paper.yaml's study under model choices the paper leaves open, and one
# Table I value the sensitivities single out, each in its folder beside results/paper.
# The base study is results/paper itself (study.variants_only: this launch neither
# re-runs nor touches it); every variant point is also started from its optimum there
# (study.basin_from).
#   monoped-opt study configs/claims.yaml
#   monoped-opt compare results/paper results/paper-zeta_alpha0 results/paper-hip-rotor \
#       results/paper-zeta_l0.4 results/paper-zeta_alpha0.1 results/paper-j_unsc_alpha0.45
# Which choices: the sensitivities dCOT*/dtheta of results/paper's optima (result.json).
# C1 (SEA/SEA above PEA/SEA, positive motor work) turns on the hip damping: a PEA hip
# pays it on the whole swing velocity, a SEA hip only on its spring's deflection rate,
# and dCOT*/dzeta_alpha is 3.5 times larger for PEA/SEA at v = 0.825-0.925. C5 (PEA/PEA
# 153 % above PEA/SEA, electrical losses, v = 0.825) moves most toward the paper's sign
# with the leg damping zeta_l. The hip rotor's inertia j_unsc_alpha moves C1 and C3 together,
# and 0.45 (Table I: 0.251) is where, to first order, C3 reaches the paper's figure (the
# claims table's "lin." beside each re-solved gap).
study:
  velocities: {start: 0.025, stop: 1.825, step: 0.1}
  configurations: [PEA/SEA, SEA/SEA]
  costs: [positive_motor_work]
  output: results/paper
  workers: null
  give_up_after: 3
  start_velocity: 1.025
  variants_only: true
  variants:
    zeta_alpha0: {model.parameters.zeta_alpha: 0.0}
    zeta_l0.4:
      model.parameters.zeta_l: 0.4
      study.configurations: [PEA/PEA, PEA/SEA]
      study.costs: [electrical_losses]
    # between docs/model.md's 0.2 and 0: also started from the zeta_alpha0 optima
    zeta_alpha0.1:
      model.parameters.zeta_alpha: 0.1
      study.basin_from: [results/paper, results/paper-zeta_alpha0]
    j_unsc_alpha0.45: {model.parameters.j_unsc_alpha: 0.45}
    # the hip damping ratio referred to the hip motor's reflected inertia,
    # b_alpha = 2 zeta_alpha sqrt(k_alpha j_rotor / ubar_alpha^2), not the leg's
    hip-rotor: {model.damping.hip: rotor_inertia}
