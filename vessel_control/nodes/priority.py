"""
Realtime scheduling of a node's process: every thread at a ``SCHED_FIFO`` priority (no ROS).

A realtime loop shares the computer with everything else on it. With the normal scheduler
a busy computer delays each callback by other processes' time slices, and the loop's delay
can pass its gains' delay margin: beside eight CPU-bound processes on two cores the paper's
ellipse never settled as three processes and diverged as one, where with ``SCHED_FIFO``
threads (which run before every normally scheduled one) both tracked as on a quiet
computer (``python -m benchmarks stress``, docs/stress.md). ros2_control's
controller_manager does the same with its ``thread_priority`` (50 by default).

Every thread of the process is raised, not only the caller: the middleware's receive
threads deliver the messages the executor waits for. Threads started later inherit the
policy of the thread that starts them.
"""

from contextlib import contextmanager
import os

__all__ = ["check_thread_priority", "DEFAULT_THREAD_PRIORITY", "fifo_priority",
           "raise_threads_to_fifo", "thread_policies"]

#: The default ``thread_priority``: ros2_control's controller_manager's.
DEFAULT_THREAD_PRIORITY = 50
_TASKS = "/proc/self/task"


def check_thread_priority(value):
    """
    Return ``value`` as a thread priority: 0 (off) or an integer from 1 to 99.

    The one check behind the executables' ``thread_priority`` parameter and ``run
    --thread-priority``. Raises ValueError saying what is allowed (a bool, a float or a
    string is no priority, even ``"50"``: parse it first).
    """
    if not isinstance(value, int) or isinstance(value, bool) or not 0 <= value <= 99:
        raise ValueError(f"must be 0 (off) or an integer from 1 to 99, got {value!r}")
    return value


def _thread_ids():
    try:
        return sorted(int(name) for name in os.listdir(_TASKS))
    except OSError:
        return [0]                     # no /proc: the calling thread only


def raise_threads_to_fifo(priority):
    """
    Put every thread of this process under ``SCHED_FIFO`` at ``priority`` (1-99).

    Returns
    -------
    str or None
        None when every thread was raised; else why not, as a sentence (the platform has
        no ``SCHED_FIFO``, or the system refused: no ``CAP_SYS_NICE`` and no ``rtprio``
        limit, a container without the capability). Threads raised before a refusal stay
        raised; a thread that ended meanwhile is skipped.

    """
    if check_thread_priority(priority) == 0:
        raise ValueError("thread priority 0 means the normal scheduler: nothing to raise")
    if not hasattr(os, "sched_setscheduler"):
        return "this platform has no SCHED_FIFO scheduling (os.sched_setscheduler)"
    param = os.sched_param(int(priority))
    for tid in _thread_ids():
        try:
            os.sched_setscheduler(tid, os.SCHED_FIFO, param)
        except ProcessLookupError:
            continue                   # the thread ended
        except OSError as exc:
            return (f"the system refused SCHED_FIFO priority {priority} ({exc.strerror}); "
                    f"allow it with an rtprio limit (/etc/security/limits.conf) or "
                    f"CAP_SYS_NICE")
    return None


def thread_policies(pid="self"):
    """Return ``{thread id: scheduling policy}`` of the threads of process ``pid``."""
    policies = {}
    for name in os.listdir(f"/proc/{pid}/task"):
        try:
            policies[int(name)] = os.sched_getscheduler(int(name))
        except ProcessLookupError:
            continue
    return policies


@contextmanager
def fifo_priority(priority):
    """
    Hold this process's threads at ``SCHED_FIFO`` ``priority`` for the block (0: leave them).

    Yields what :func:`raise_threads_to_fifo` returns (None, or why not). After the block
    every thread is back on the policy the calling thread had before (a realtime run
    inside a longer process: what follows it, CPU-bound, must not keep the priority).
    """
    if priority == 0 or not hasattr(os, "sched_setscheduler"):
        yield None if priority == 0 else raise_threads_to_fifo(priority)
        return
    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        yield raise_threads_to_fifo(priority)
    finally:
        for tid in _thread_ids():
            try:
                os.sched_setscheduler(tid, policy, param)
            except OSError:
                continue               # ended, or already back
