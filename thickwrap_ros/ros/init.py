"""
Start-up shared by the executables: rclpy without its signal handlers.

rclpy's own SIGINT handler shuts the context down from a thread of its own, at once, while
the node's other threads may still be inside rcl calls (a take, a publish, a wait). Here
SIGINT and SIGTERM raise KeyboardInterrupt in the main thread instead, and the executable
stops its threads first, then destroys the node and shuts the context down.

Before rcl reads them, every ``--params-file`` is parsed as YAML here: rcl refuses a file
with a syntax error by raising from ``rclpy.init`` (a traceback, with the line only), so a
syntax error ends the executable with one line naming the file, the line and the column,
and exit code 2.
"""

import os
import signal
import sys

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from ..model.model_file import yaml_syntax_error

SIGNALS = (signal.SIGINT, signal.SIGTERM)


#: While True, a signal is noted in ``_pending`` instead of raised (``executor``).
_held = False
_pending = False


def _interrupt(signum, frame):
    """Raise KeyboardInterrupt once; a second signal ends the process at once."""
    global _pending
    for sig in SIGNALS:
        signal.signal(sig, signal.SIG_DFL)
    if _held:
        _pending = True
        return
    raise KeyboardInterrupt


def executor(node) -> SingleThreadedExecutor:
    """
    Build a SingleThreadedExecutor serving ``node``, with SIGINT and SIGTERM held.

    rclpy's ``Executor.__del__`` reads attributes that its ``__init__`` sets one by one: a
    KeyboardInterrupt raised in between leaves an executor whose collection prints a
    traceback at exit. A signal that arrives meanwhile is raised as KeyboardInterrupt once
    the executor is whole and serves the node.
    """
    global _held, _pending
    _held = True
    try:
        ex = SingleThreadedExecutor()
        ex.add_node(node)
    finally:
        _held = False
    if _pending:
        _pending = False
        raise KeyboardInterrupt
    return ex


def init(args=None) -> None:
    """
    Call rclpy.init without rclpy's signal handlers; SIGINT and SIGTERM raise KeyboardInterrupt.

    A process started in the background by a non-interactive shell inherits SIGINT as
    ignored; the handler is set explicitly so that Ctrl-C and ``kill -INT`` always stop it.
    A ``--params-file`` in ``args`` (default ``sys.argv``) whose YAML does not parse raises
    SystemExit(2) after one line on stderr.
    """
    argv = list(sys.argv if args is None else args)
    for k, a in enumerate(argv[:-1]):
        if a == '--params-file':
            error = yaml_syntax_error(argv[k + 1])
            if error:
                print(f'{os.path.basename(argv[0] if argv else "")}: {error}', file=sys.stderr)
                raise SystemExit(2)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    for sig in SIGNALS:
        signal.signal(sig, _interrupt)
