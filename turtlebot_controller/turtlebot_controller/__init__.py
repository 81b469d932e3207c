"""Policy runtime on a real or simulated TurtleBot 4: observation from its topics, hardware protection layer."""
