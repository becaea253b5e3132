"""The suite's QoS choices, in one place for the nodes that publish and subscribe them.

- ``COMMAND_QOS``: armature voltage commands, reliable, depth 1: only the newest command
  matters; an older one still queued is stale (the driver's watchdog bounds what a lost one
  can do).
- ``LATEST_SAMPLE_QOS``: what a node that *acts* on the sensors or the contact estimate reads:
  best effort, depth 1. At 1 kHz on a loaded machine a deeper queue makes such a node work
  through samples that are already old, adding latency and burning the CPU it is short of;
  with depth 1 it sheds them and steps on the newest.
"""
from __future__ import annotations

from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

COMMAND_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
LATEST_SAMPLE_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                               reliability=ReliabilityPolicy.BEST_EFFORT)
