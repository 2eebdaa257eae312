# docs/noise_trial.yaml (5% sensing noise, 10% message loss) with command smoothing 0.8
bearing_noise: 0.05     # rad
distance_noise: 0.05    # relative
heading_noise: 0.05     # rad
message_loss: 0.1       # per link and tick
neighbour_timeout: 3    # ticks a neighbour whose messages are lost is kept (the default)
controller:
  command_smoothing: 0.8  # share of the last command kept (swarm_robot.smoothing)
