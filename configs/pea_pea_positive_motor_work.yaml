# PEA hip / PEA leg, cost: positive_motor_work. Keys not given take the defaults of configs/default.yaml.
model:
  hip: PEA
  leg: PEA
problem:
  cost: positive_motor_work
  velocity: 1.025
output:
  directory: results/pea_pea_positive_motor_work
