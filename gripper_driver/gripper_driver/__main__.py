"""``driver`` and ``python -m gripper_driver``: the node, with a stop signal that comes
during its imports held for it (gripper_common.stop_signals.run_held)."""
from gripper_common.stop_signals import run_held


def main() -> None:
    run_held('gripper_driver.driver_node')


if __name__ == '__main__':
    main()
