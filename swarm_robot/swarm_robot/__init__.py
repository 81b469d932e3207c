"""The TurtleBot 4-like robot shared by the simulator and the real robot (see README.md)."""
