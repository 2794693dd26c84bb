# PEA hip / PEA leg, cost: electrical_losses. Keys not given take the defaults of configs/default.yaml.
model:
  hip: PEA
  leg: PEA
problem:
  cost: electrical_losses
  velocity: 1.025
output:
  directory: results/pea_pea_electrical_losses
