# Parameters of the simulator node (swarm_sim_node.node), rclpy --params-file format.
# `swarmgail sim` sets robots, arena_file, seed and rate_factor from its command line.
swarm_sim:
  ros__parameters:
    physics_dt: 0.1          # s, integration step (the clock advances by this per step)
    rate_factor: 1.0         # simulated seconds per wall second; 0 = as fast as possible
    publish_rate: 10.0       # Hz of simulated time: odom, scan, bumper, ground_color, pose
    cmd_timeout: 0.5         # s of simulated time; a robot without a newer cmd_vel stops
    cmd_vel_stamped: false   # true: geometry_msgs/TwistStamped on /robot_i/cmd_vel
    scan_beams: 360          # beams of /robot_i/scan over the full circle
    scan_range_max: 3.0      # m; beams with no robot within it read +inf
    warn_period: 5.0         # wall s between repeated cmd_vel warnings about one robot
    scan_walls: false        # true: the scan also sees the arena's bounds and walls, as a real lidar does
    protection: false        # true: every robot behind the real robots' hardware protection layer
    paused: false            # true: start paused (resume with ~/resume); sensors republished every second
