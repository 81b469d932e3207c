"""Stop/Random/Come/Leave/Deploy behaviours, selection and beacon control, and demonstration scripts.

The pure, batched numpy core: :mod:`swarm_behaviors.commands` (the JSON command and beacon
schema), :mod:`swarm_behaviors.controller` (the behaviours), :mod:`swarm_behaviors.script`
(demonstration timelines) and :mod:`swarm_behaviors.missions` (the scripted demonstrations of the six missions).
The ROS node is a thin shell around them. Replaying a script in-process with features and
rewards (``swarm_bags.rollout.rollout_script``) lives with the trainer: this package
depends on the simulator only.
"""
