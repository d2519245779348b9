"""Operating-system names of the node's threads, so that /proc and ``top -H`` tell them apart."""

import ctypes

#: prctl option that names the calling thread (linux/prctl.h).
_PR_SET_NAME = 15


def name_os_thread(name: str) -> None:
    """Give the calling thread ``name`` (at most 15 bytes) in /proc/<pid>/task/<tid>/comm."""
    try:
        ctypes.CDLL(None).prctl(_PR_SET_NAME, name.encode()[:15], 0, 0, 0)
    except (OSError, AttributeError):  # not Linux: the name is only cosmetic
        pass
