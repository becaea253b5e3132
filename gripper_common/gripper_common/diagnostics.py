"""The suite's one way of publishing a node's health on /diagnostics."""
from __future__ import annotations

from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue


def publish_status(node, publisher, status: DiagnosticStatus, values: dict[str, Any]) -> None:
    """Attach ``values`` as key/value strings to ``status`` and publish it, stamped now."""
    status.values = [KeyValue(key=key, value=str(value)) for key, value in values.items()]
    array = DiagnosticArray(status=[status])
    array.header.stamp = node.get_clock().now().to_msg()
    publisher.publish(array)
