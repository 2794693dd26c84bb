# SEA hip / SEA leg, cost: positive_electrical_work. Keys not given take the defaults of configs/default.yaml.
model:
  hip: SEA
  leg: SEA
problem:
  cost: positive_electrical_work
  velocity: 1.025
output:
  directory: results/sea_sea_positive_electrical_work
