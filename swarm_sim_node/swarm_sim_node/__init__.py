"""Arena model, TurtleBot 4 robot model and the batched swarm simulator."""
