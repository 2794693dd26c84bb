# monoped-opt default run: PEA hip, SEA leg, positive motor work, v = 1.025 sqrt(g l_o).
# Every key is shown with its default value; a key you leave out takes that default.
# Units are normalized (m_o = l_o = g = 1), see docs/model.md.

model:
  hip: PEA            # PEA | SEA
  leg: SEA            # PEA | SEA
  parameters: {}      # overrides of fixed Table I parameters, e.g. {m3: 0.12, zeta_l: 0.1}
  free_parameters: {} # initial guesses / tighter bounds, e.g. {k_l: {initial: 25, lower: 5}}
  damping:            # what each damping ratio refers to, b = 2 zeta sqrt(k I) (the paper leaves it open)
    hip: leg_inertia  # I = j_leg, the leg about the hip (docs/model.md) | rotor_inertia (j_unsc_alpha / ubar_alpha^2) | coefficient
    leg: lower_leg    # I = m3 (docs/model.md) | total_mass (m1 + m2 + m3) | rotor_inertia (j_unsc_l / ubar_l^2) | coefficient
    hip_coefficient: null  # b_alpha itself when hip is coefficient (independent of k_alpha and zeta_alpha)
    leg_coefficient: null  # b_l itself when leg is coefficient

problem:
  cost: positive_motor_work   # positive_motor_work | electrical_losses | positive_electrical_work
  velocity: 1.025             # average forward speed v
  intervals:                  # shooting intervals per phase
    descent: 8                # flight, apex -> touchdown
    stance: 12
    ascent: 8                 # flight, liftoff -> apex
  discretization:             # the grid refined from `intervals` until the COT is converged in it (README: Accuracy)
    tolerance: 1.0e-3         # estimated relative distance of the COT from the continuous-time optimum to reach (null: no refinement, no estimate)
    max_rounds: 6             # refinement rounds at most, each warm from the last optimum
    max_intervals: 600        # all phases together
    confirm: true             # a stop confirmed on the grid bisected everywhere (the error at least what it gains)
  constraints:
    leg_length: true          # l_min <= l <= l_max
    motor_position: true      # SEA |u_alpha| <= pi/4, |u_l| <= 0.15
    motor_force: true         # |F| <= c_lim P_max / ubar
    motor_velocity: true      # |w| <= ubar (1 - c_lim)
    swing_clearance: 0.01     # flight: y_f - r_foot >= c s(tau), cubic taper at contact, 0 disables
    touchdown_speed: 0.05     # the foot descends at touchdown at least this fast (a transversal event; docs/model.md section 4)
    friction_cone: false      # stance |lambda_x| <= mu lambda_y (off, as in the paper)
    friction_coefficient: 1.0
    samples_per_interval: 3   # bounds, clearance and lambda_y >= 0 between nodes: at least this many integrator steps per interval (null: every step)
    sample_stride: 2          # ... and at least one every this many steps (null: no such floor)
  smoothing: 0.001            # width of the smooth max(., 0) used while solving
  integrator:
    scheme: rk8               # rk4 | rk8 (fixed steps) | rkf45 | dopri5 (error-controlled)
    steps_per_interval: 2     # fixed-step schemes: initial count, raised to meet the stages' integration tolerance
    refine: phase             # raise the steps per phase (the same in all its intervals) | per interval
    rtol: 1.0e-8              # error-controlled schemes
    atol: 1.0e-10
  transcription: lifted       # lifted (node states are variables, block-sparse) | condensed (eliminated per phase)

solver:                       # Ipopt, through a staged homotopy (docs/design.md: Homotopy)
  tolerance: 1.0e-6
  constraint_tolerance: 1.0e-8  # Ipopt's constr_viol_tol (absolute)
  max_iterations: 500         # per stage
  hessian_approximation: exact  # exact (block-wise, from the sensitivities) | limited-memory
  print_level: 0              # Ipopt's own output (0: only one line per stage)
  warm_start_mu: 1.0e-6       # Ipopt's mu_init for a stage started warm from the previous one
  options: {}                 # any further Ipopt option, e.g. {mu_strategy: adaptive}
  starts:                     # multi-start: the built-in hop guess with these knobs (null: derived); a fallback start runs only when no start before it is certified
  - {k_l: 25.0, flight_time: 0.6, stance_fraction: 0.8, leg_length: 1.0, speed_margin: 1.5, k_alpha: 0.01, ubar_alpha: null, ubar_l: null, fallback: false}
  - {k_l: 50.0, flight_time: 0.9, stance_fraction: 0.8, leg_length: 1.0, speed_margin: 1.5, k_alpha: 0.01, ubar_alpha: null, ubar_l: null, fallback: false}
  - {k_l: 25.0, flight_time: 0.6, stance_fraction: 0.8, leg_length: 1.0, speed_margin: 1.5, k_alpha: null, ubar_alpha: null, ubar_l: null, fallback: true}
  - {k_l: 100.0, flight_time: 0.6, stance_fraction: 0.8, leg_length: 1.0, speed_margin: 1.5, k_alpha: null, ubar_alpha: null, ubar_l: null, fallback: true}
  homotopy:                   # stages, each from the previous one's solution (smoothing null: problem.smoothing)
  - {name: settle, objective: effort, smoothing: null, parameters: fixed, durations: free, motor_limits: false, limit_scale: 1.0, limit_slack: 0.0, proximal_durations: 10.0, intervals: null, max_iterations: null, tolerance: null, constraint_tolerance: null, options: {}, integration_tolerance: 1.0e-3, restart: false}
  - {name: limits10, objective: cost, smoothing: 1.0, parameters: free, durations: free, motor_limits: true, limit_scale: 10.0, limit_slack: 0.0, proximal_durations: 0.1, intervals: null, max_iterations: null, tolerance: 1.0e-2, constraint_tolerance: 1.0e-3, options: {}, integration_tolerance: 1.0e-3, restart: false}
  - {name: limits5, objective: cost, smoothing: 1.0, parameters: free, durations: free, motor_limits: true, limit_scale: 5.0, limit_slack: 0.0, proximal_durations: 0.0, intervals: null, max_iterations: null, tolerance: 1.0e-2, constraint_tolerance: 1.0e-3, options: {}, integration_tolerance: 1.0e-3, restart: false}
  - {name: limits3, objective: cost, smoothing: 1.0, parameters: free, durations: free, motor_limits: true, limit_scale: 3.0, limit_slack: 0.0, proximal_durations: 0.0, intervals: null, max_iterations: null, tolerance: 1.0e-2, constraint_tolerance: 1.0e-3, options: {}, integration_tolerance: 1.0e-3, restart: false}
  - {name: limits2, objective: cost, smoothing: 1.0, parameters: free, durations: free, motor_limits: true, limit_scale: 2.0, limit_slack: 0.0, proximal_durations: 0.0, intervals: null, max_iterations: null, tolerance: 1.0e-2, constraint_tolerance: 1.0e-3, options: {}, integration_tolerance: 1.0e-3, restart: false}
  - {name: limits1.5, objective: cost, smoothing: 1.0, parameters: free, durations: free, motor_limits: true, limit_scale: 1.5, limit_slack: 0.0, proximal_durations: 0.0, intervals: null, max_iterations: null, tolerance: 1.0e-2, constraint_tolerance: 1.0e-3, options: {}, integration_tolerance: 1.0e-3, restart: false}
  - {name: limits1.2, objective: cost, smoothing: 1.0, parameters: free, durations: free, motor_limits: true, limit_scale: 1.2, limit_slack: 0.0, proximal_durations: 0.0, intervals: null, max_iterations: null, tolerance: 1.0e-2, constraint_tolerance: 1.0e-3, options: {}, integration_tolerance: 1.0e-3, restart: false}
  - {name: limits1, objective: cost, smoothing: 1.0, parameters: free, durations: free, motor_limits: true, limit_scale: 1.0, limit_slack: 0.0, proximal_durations: 0.0, intervals: null, max_iterations: null, tolerance: 1.0e-2, constraint_tolerance: 1.0e-3, options: {}, integration_tolerance: 1.0e-3, restart: false}
  - {name: cost0.1, objective: cost, smoothing: 0.1, parameters: free, durations: free, motor_limits: true, limit_scale: 1.0, limit_slack: 0.0, proximal_durations: 0.0, intervals: null, max_iterations: null, tolerance: null, constraint_tolerance: null, options: {}, integration_tolerance: 1.0e-3, restart: false}
  - {name: cost0.01, objective: cost, smoothing: 0.01, parameters: free, durations: free, motor_limits: true, limit_scale: 1.0, limit_slack: 0.0, proximal_durations: 0.0, intervals: null, max_iterations: null, tolerance: null, constraint_tolerance: null, options: {}, integration_tolerance: 1.0e-6, restart: false}
  - {name: cost, objective: cost, smoothing: null, parameters: free, durations: free, motor_limits: true, limit_scale: 1.0, limit_slack: 0.0, proximal_durations: 0.0, intervals: null, max_iterations: null, tolerance: null, constraint_tolerance: null, options: {}, integration_tolerance: 1.0e-7, restart: true}
  continue_on_iteration_limit: true  # a stage before the last that runs out of iterations hands its last iterate on (false: the start ends there)
  threads: 1                  # threads sharing the exact Hessian's intervals (2 made no iteration faster on 2 cores)
  processes: null             # `run`: processes solving the starts that are not fallbacks side by side (null: one per core; 1: one after another)

certificate:                  # re-simulation with events of every optimum (docs/design.md: Certificates)
  state_tolerance: 1.0e-6     # node states vs the re-simulation (state-scale units)
  time_tolerance: 1.0e-6      # switching times
  constraint_tolerance: 1.0e-4  # path constraints and bounds between the NLP's samples
  energy_tolerance: 1.0e-5    # energy balance, relative to the positive motor work
  refinements: 2              # re-solves with doubled steps where the failure is the discretization's

study:                        # used by `monoped-opt study`
  velocities: {start: 0.025, stop: 1.825, step: 0.1}   # or a list [0.025, 0.525]
  configurations: [PEA/PEA, PEA/SEA, SEA/PEA, SEA/SEA] # hip/leg
  costs: [positive_motor_work, electrical_losses, positive_electrical_work]
  output: results/study
  workers: null               # parallel chains (local processes); null: the number of cores
  scheduler: null             # or a Dask scheduler, tcp://HOST:PORT (pip install 'monoped-opt[cluster]')
  give_up_after: 3            # a sweep stops after this many failed speeds in a row (null: never)
  start_velocity: 1.025       # each chain starts at the grid speed nearest this, sweeps up, then down (null: the lowest, up)
  retry_failed: false         # on a resume, solve every point without a certified result again (after a change of code or config)
  refine_unconverged: false   # on a resume, refine again every certified point whose grid did not converge (no error bar, or one above the tolerance)
  neighbour_passes: 3         # then every point warm from each certified neighbour optimum it was not tried from, repeated while one improves (0: only failing or spiking points)
  cross_cost_within: 0.1      # ... and from another cost's optimum at its speed where that motion, costed with this cost, is within this fraction of the point's COT (null: always)
  seed_velocities: []         # more speeds where every chain starts from the built-in guess (segments: more parallel work, other basins)
  predictor: tangent          # the next speed starts from the last optimum moved along its tangent (from its KKT system) where it is trusted for the step (second-order conditions, no active-set change) | previous (as it is)
  warm_iterations: 150        # Ipopt's iteration cap of a warm step
  step_halvings: 1            # a failed speed step is halved this many times (the midpoint first)
  variants: {}                # the same study under named model choices, each into the sibling folder <output>-<name>, e.g. {zeta0: {model.parameters.zeta_alpha: 0.0}, rotor: {model.damping.hip: rotor_inertia}}
  variants_only: false        # true: run the variants only (the base study in output is one made before, left alone)
  basin_from: []              # other study folders whose certified optimum at a point is one more basin start there (a variant: the base study's folder)

output:                       # used by `monoped-opt run` (figures: `monoped-opt plot DIR`)
  directory: results/run
