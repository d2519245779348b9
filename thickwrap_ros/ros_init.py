"""
Start-up shared by the executables: rclpy without its signal handlers.

rclpy's own SIGINT handler shuts the context down from a thread of its own, at once, while
the node's other threads may still be inside rcl calls (a take, a publish, a wait). Here
SIGINT and SIGTERM raise KeyboardInterrupt in the main thread instead, and the executable
stops its threads first, then destroys the node and shuts the context down.
"""

import signal

import rclpy
from rclpy.signals import SignalHandlerOptions

SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _interrupt(signum, frame):
    """Raise KeyboardInterrupt once; a second signal ends the process at once."""
    for sig in SIGNALS:
        signal.signal(sig, signal.SIG_DFL)
    raise KeyboardInterrupt


def init(args=None) -> None:
    """
    Call rclpy.init without rclpy's signal handlers; SIGINT and SIGTERM raise KeyboardInterrupt.

    A process started in the background by a non-interactive shell inherits SIGINT as
    ignored; the handler is set explicitly so that Ctrl-C and ``kill -INT`` always stop it.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    for sig in SIGNALS:
        signal.signal(sig, _interrupt)
