# Parameters of the behaviours node (swarm_behaviors.node), rclpy --params-file format.
# `swarmgail sim` sets robots, arena_file, seed and use_sim_time.
swarm_behaviors:
  ros__parameters:
    rate: 10.0               # Hz: behaviour steps and cmd_vel messages
    pose_timeout: 1.0        # s; a robot with an older pose is commanded to stand still
    pose_topic: /vicon/robot_{i}/robot_{i}
    bumper_topic: /robot_{i}/bumper
    cmd_vel_topic: /robot_{i}/cmd_vel
    cmd_vel_stamped: false
    reliable: true           # false: best-effort subscriptions (sensor-data QoS drivers)
    release_period: 1.0      # s between checks for other publishers of a robot's cmd_vel (then released)
