"""The swarm's ROS 2 interface plumbing, below every other package (see README.md)."""
