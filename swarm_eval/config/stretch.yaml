# One trial with strategy "stretch" (ours, beyond the paper: All plus critical-link tension
# and demand flow): parameters for every node (world, robot processes, evaluator, recorder).
# Pass it with
#   swarm-launch --params-file FILE   or   ros2 run <pkg> <exe> --ros-args --params-file FILE
# World keys: swarm_world.scenario.Scenario; controller keys (weights, thresholds):
# swarm_robot.params.ControllerParams; see the package READMEs. swarm-launch reads only the
# /** section; numbers follow YAML 1.2 (5e-3 is a float). A trial YAML (keys at the top
# level) is for swarm-sim / swarm-sweep --config instead.
/**:
  ros__parameters:
    strategy: stretch
    robots: 400
    leaders: 5
    failure_rate: 0.0     # probability per robot per simulated second
    seed: 0
    max_time: 600.0       # s (simulated)
    radio_range: 1.2      # m
    robot_radius: 0.05    # m
    warmup_ticks: 100
