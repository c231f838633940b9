"""Worker processes die with the sweep that started them.

A local pool's workers are forked from a fork server, itself started by the sweep's process. If
that process is killed (SIGKILL, or SIGTERM, whose default action ends it without any clean-up),
nothing would tell the server and the workers to stop: they stayed alive, holding ~500 MB.
Two ties, both set up before any work:

- Linux: ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` (``man 2 prctl``): the kernel kills the process as
  soon as its parent ends; the fork server is tied to the sweep's process, every worker to the
  fork server (a chain: killing the sweep ends the server, which ends the workers).
- Every platform: a daemon thread that waits for the sweep's process to end (a pidfd on Linux,
  immune to the reuse of the pid; elsewhere a poll every 0.5 s) and then ends this process.
  The fork server gets no thread (forking a multi-threaded process is unsafe).
"""

from __future__ import annotations

import os
import signal
import sys
import threading

__all__ = ["PARENT_ENV", "tie_to"]

PARENT_ENV = "DRIVETRAIN_SWEEP_PARENT"
"""Environment variable with the pid of the sweep's process, read by the fork server."""

PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def _parent_death_signal() -> bool:
    """Ask the kernel to SIGKILL this process when its parent ends (Linux only)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        return int(libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)) == 0
    except (OSError, AttributeError):
        return False


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True  # exists, owned by another user
    return True


def _watch(pid: int) -> None:
    fd = None
    if hasattr(os, "pidfd_open"):
        try:
            fd = os.pidfd_open(pid)
        except OSError:
            fd = None
    if fd is not None:
        import select

        select.select([fd], [], [])  # readable when the process has ended
    else:
        import time

        while _alive(pid):
            time.sleep(0.5)
    os._exit(1)


def tie_to(pid: int, *, thread: bool = True) -> None:
    """End this process when the process ``pid`` (the sweep's) ends.

    Parameters
    ----------
    pid
        The process to die with.
    thread
        Also watch ``pid`` from a daemon thread (not in the fork server).
    """
    if pid == os.getpid():
        return
    _parent_death_signal()  # tied to the parent: the sweep's process, or the fork server
    if not _alive(pid):  # it ended before the tie was made
        os._exit(1)
    if thread:
        threading.Thread(target=_watch, args=(pid,), name="drivetrain-lifeline",
                         daemon=True).start()
