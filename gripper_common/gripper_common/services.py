"""Calling a service from a plain (non-spinning) node: the suite's one way, with timeouts."""
from __future__ import annotations

import rclpy


class ServiceUnavailable(RuntimeError):
    """No server came up, or it did not answer, within the timeout."""


def call_service(node, service_type, name: str, request, timeout_s: float):
    """Wait up to ``timeout_s`` for the server, call it, spin ``node`` up to ``timeout_s`` for
    the reply and return it; raise :class:`ServiceUnavailable` naming the service otherwise."""
    client = node.create_client(service_type, name)
    try:
        if not client.wait_for_service(timeout_sec=timeout_s):
            raise ServiceUnavailable(f'no service {name} after {timeout_s:g} s')
        future = client.call_async(request)
        rclpy.spin_until_future_complete(node, future, timeout_sec=timeout_s)
        if not future.done() or future.result() is None:
            raise ServiceUnavailable(f'{name} did not answer in {timeout_s:g} s')
        return future.result()
    finally:
        node.destroy_client(client)
