"""The names of the paper's six missions (section IV-A), in the paper's order.

An arena file names the mission it belongs to; the feature aggregator holds each
mission's reward, the behaviours package its scripted demonstration.
"""

MISSIONS = ("standing_still", "full_speed", "controlled_speed", "aggregation", "dispersion", "foraging")
