# docs/noise_trial.yaml (5% sensing noise, 10% message loss) without command smoothing,
# i.e. with the paper's controller
bearing_noise: 0.05     # rad
distance_noise: 0.05    # relative
heading_noise: 0.05     # rad
message_loss: 0.1       # per link and tick
neighbour_timeout: 3    # ticks a neighbour whose messages are lost is kept (the default)
controller:
  command_smoothing: 0.0  # off (the default is 0.8, swarm_robot.rules.smoothing)
