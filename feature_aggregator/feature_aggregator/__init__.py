"""The 23 swarm-level features, mission rewards and the aggregator node.

The pure, batched numpy core lives in :mod:`feature_aggregator.features` and
:mod:`feature_aggregator.rewards`; the ROS node is a thin shell around them.
"""
