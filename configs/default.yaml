# monoped-opt default run: PEA hip, SEA leg, positive motor work, v = 1.025 sqrt(g l_o).
# Every key is shown with its default value; a key you leave out takes that default.
# Units are normalized (m_o = l_o = g = 1), see MODEL.md.

model:
  hip: PEA            # PEA | SEA
  leg: SEA            # PEA | SEA
  parameters: {}      # overrides of fixed Table I parameters, e.g. {m3: 0.12, zeta_l: 0.1}
  free_parameters: {} # initial guesses / tighter bounds, e.g. {k_l: {initial: 25, lower: 5}}

problem:
  cost: positive_motor_work   # positive_motor_work | electrical_losses | positive_electrical_work
  velocity: 1.025             # average forward speed v
  intervals:                  # shooting intervals per phase
    descent: 10               # flight, apex -> touchdown
    stance: 10
    ascent: 10                # flight, liftoff -> apex
  constraints:
    leg_length: true          # l_min <= l <= l_max
    motor_position: true      # SEA |u_alpha| <= pi/4, |u_l| <= 0.15
    motor_force: true         # |F| <= c_lim P_max / ubar
    motor_velocity: true      # |w| <= ubar (1 - c_lim)
    swing_clearance: 0.01     # flight: y_f - r_foot >= c s(t), 0 disables
    friction_cone: false      # stance |lambda_x| <= mu lambda_y (off, as in the paper)
    friction_coefficient: 1.0
  smoothing: 0.001            # width of the smooth max(., 0) used while solving
  integrator:
    scheme: rk4               # rk4 | rkf45 | dopri5
    steps_per_interval: 4     # fixed-step schemes
    rtol: 1.0e-8              # error-controlled schemes
    atol: 1.0e-10

solver:                       # Ipopt
  tolerance: 1.0e-6
  max_iterations: 1000
  hessian_approximation: limited-memory   # limited-memory | exact
  print_level: 5
  options: {}                 # any further Ipopt option, e.g. {mu_strategy: adaptive}

study:                        # used by `monoped-opt study`
  velocities: {start: 0.025, stop: 1.825, step: 0.1}   # or a list [0.025, 0.525]
  configurations: [PEA/PEA, PEA/SEA, SEA/PEA, SEA/SEA] # hip/leg
  costs: [positive_motor_work, electrical_losses, positive_electrical_work]
  output: results/study
  workers: 1

output:                       # used by `monoped-opt run`
  directory: results/run
  plots: true
  save_trajectory: true
