# The paper's study (docs/model.md section 5): 4 configurations x 3 costs x 19 speeds = 228
# problems, v = 0.025 ... 1.825 in steps of 0.1. Everything else is configs/default.yaml's.
#   monoped-opt study configs/paper.yaml      (resumes where a killed run stopped)
#   monoped-opt plot results/paper; monoped-opt compare results/paper
study:
  velocities: {start: 0.025, stop: 1.825, step: 0.1}
  configurations: [PEA/PEA, PEA/SEA, SEA/PEA, SEA/SEA]
  costs: [positive_motor_work, electrical_losses, positive_electrical_work]
  output: results/paper
  workers: null
  give_up_after: 3
  start_velocity: 1.025
