# Parameters of the feature aggregator node (feature_aggregator.node), rclpy --params-file format.
# `swarmgail sim` sets robots, arena_file, mission and use_sim_time.
feature_aggregator:
  ros__parameters:
    control_period: 1.0      # s of message-stamp time between feature vectors
    max_latency: 0.5         # s a tick waits for a lagging pose/odom stream
    pose_topic: /vicon/robot_{i}/robot_{i}
    odom_topic: /robot_{i}/odom
    ground_color_topic: /robot_{i}/ground_color
    # arena: colour looked up from the arena at the sampled pose (stamp-exact; the
    # simulator computes its colour topic the same way); topic: latest /robot_i/ground_color
    ground_color_source: arena
    reliable: true
    target_speed: 0.1        # m/s, the controlled_speed mission's target
    # s of stamp time: the next ~/reset puts its ticks on episode_start + k * control_period and
    # ignores older messages (set by `swarmgail demo`; consumed by the reset); -1 = none
    episode_start: -1.0
