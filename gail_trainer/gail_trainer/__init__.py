"""SwarmGAIL training: the vectorised swarm env, GAIL with a swarm-level discriminator, the PPO baseline,
policy export and evaluation.

Pure cores (no ROS): :mod:`.swarm_task` (mission task over a simulator backend), :mod:`.swarm_vec_env`
(the SB3 VecEnv of agent slots), :mod:`.networks` (policy extractor, discriminator), :mod:`.gail` and
:mod:`.ppo` (training runs), :mod:`.evaluation`. :mod:`.ros_node` is the trainer as a ROS 2 node
driving lock-step simulator nodes.
"""
