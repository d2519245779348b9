"""Start-up shared by the executables: rclpy with SIGTERM handled like SIGINT."""
import signal

import rclpy


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


def init(args=None) -> None:
    """rclpy.init, and SIGTERM raises KeyboardInterrupt so that shutdown paths run."""
    rclpy.init(args=args)
    signal.signal(signal.SIGTERM, _raise_interrupt)
