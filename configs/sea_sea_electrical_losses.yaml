# SEA hip / SEA leg, cost: electrical_losses. Keys not given take the defaults of configs/default.yaml.
model:
  hip: SEA
  leg: SEA
problem:
  cost: electrical_losses
  velocity: 1.025
output:
  directory: results/sea_sea_electrical_losses
