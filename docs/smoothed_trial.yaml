# No noise, no loss; command smoothing 0.8: the noiseless reference of noise_smoothed_trial.yaml
controller:
  command_smoothing: 0.8  # share of the last command kept (swarm_robot.smoothing)
