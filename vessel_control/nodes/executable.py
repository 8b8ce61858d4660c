"""The ``main()`` of the package's node executables: build, spin, stop on a signal, shut down."""

import signal
import sys
import time

from rcl_interfaces.msg import ParameterDescriptor, ParameterType
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions

from vessel_control.core.errors import ParameterError, VesselControlError
from vessel_control.nodes.base import RCLError
from vessel_control.nodes.executors import DEFAULT_EXECUTOR, EXECUTORS, make_executor
from vessel_control.nodes.parameters import STARTUP_ERRORS
from vessel_control.nodes.priority import (check_thread_priority, DEFAULT_THREAD_PRIORITY,
                                           raise_threads_to_fifo)
from vessel_control.nodes.stop_deadline import STOP_DEADLINE, StopDeadline
from vessel_control.params.files import read_yaml_file
from vessel_control.params.sections import params_files_in_args

__all__ = ["EXECUTOR_PARAMETER", "FINALIZED_LINGER", "PRIORITY_PARAMETER", "SHUTDOWN_POLL_PERIOD",
           "run"]

#: Wall-clock period (s) at which an executable's executor wakes to notice a shutdown.
SHUTDOWN_POLL_PERIOD = 0.5
#: How long (wall-clock s) a node finalized by a ``shutdown`` service call spins on before
#: its executable ends: the reply is written, but a process that exits at once can take it
#: with it, and the caller (``ros2 lifecycle set``) then waits for it forever.
FINALIZED_LINGER = 1.0


#: The parameter of every executable that chooses its executor (see :func:`run`).
EXECUTOR_PARAMETER = "executor"


def _declare_executor(node):
    """Declare the executor parameter on ``node`` (read-only) and return its value."""
    if not node.has_parameter(EXECUTOR_PARAMETER):
        node.declare_parameter(EXECUTOR_PARAMETER, DEFAULT_EXECUTOR, ParameterDescriptor(
            description=f"executor this process spins on: {' or '.join(EXECUTORS)} "
                        f"(events: rclpy's experimental EventsExecutor, single: the "
                        f"SingleThreadedExecutor; see docs/executors.md)",
            type=ParameterType.PARAMETER_STRING, read_only=True,
            additional_constraints=f"one of {', '.join(EXECUTORS)}"))
    return node.get_parameter(EXECUTOR_PARAMETER).value


#: The parameter of every executable that sets its threads' realtime priority.
PRIORITY_PARAMETER = "thread_priority"


def _declare_priority(node):
    """Declare the thread priority parameter on ``node`` (read-only); return its value."""
    if not node.has_parameter(PRIORITY_PARAMETER):
        node.declare_parameter(PRIORITY_PARAMETER, DEFAULT_THREAD_PRIORITY, ParameterDescriptor(
            description="SCHED_FIFO priority of the process's threads while the node runs "
                        "on wall-clock time (realtime mode; as ros2_control's "
                        "controller_manager); 0 leaves the normal scheduler. Lockstep runs "
                        "as fast as it can and is never raised (see docs/executors.md)",
            type=ParameterType.PARAMETER_INTEGER, read_only=True,
            additional_constraints="0 (off) or 1 to 99"))
    value = node.get_parameter(PRIORITY_PARAMETER).value
    try:
        return check_thread_priority(value)
    except ValueError as exc:
        raise ParameterError(f"{PRIORITY_PARAMETER} {exc}") from None


def _raise_priority(node, priority):
    """Raise the process's threads for a node paced by the wall clock; say what happened."""
    paced = getattr(node, "paced_by_wall_clock", None)
    if priority == 0 or paced is None or not paced():
        why = "thread_priority 0" if priority == 0 else "not a realtime node of the loop"
        node.get_logger().debug(f"threads on the normal scheduler ({why})")
        return
    refused = raise_threads_to_fifo(priority)
    if refused is None:
        node.get_logger().info(f"threads at SCHED_FIFO priority {priority} (thread_priority)")
    else:
        node.get_logger().warning(
            f"{refused}: the node shares the CPU with every other process, and on a busy "
            f"computer the loop's delay can pass its gains' delay margin "
            f"(thread_priority: 0 runs on the normal scheduler without this warning)")


#: The signals that stop an executable.
_STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _keep_awake():
    """Nothing to do: the timer only wakes the executor."""


def _file_problems(args):
    """
    Say what is wrong with the ``--params-file`` arguments in ``args``, one sentence each.

    Checked before rcl reads them, which would refuse a missing file or broken YAML with
    an exception that names neither the line nor the fix. The layout is rcl's to check
    (it takes nested namespaces, and launch_ros's tags).
    """
    problems = []
    for path in params_files_in_args(args):
        try:
            read_yaml_file(path)
        except FileNotFoundError:
            problems.append(f"--params-file {path}: no such file; give the path of an "
                            f"existing parameters file")
        except OSError as exc:
            problems.append(f"--params-file {path}: cannot be read ({exc.strerror})")
        except VesselControlError as exc:
            problems.append(f"--params-file {exc}")
    return problems


def _refuse(name, problems):
    """Print each problem on a line of its own on stderr; return the exit status 1."""
    for problem in problems:
        print(f"{name}: invalid parameters: {problem}", file=sys.stderr)
    return 1


def _problems(exc):
    """Return the sentences of a start-up error: those of a ParameterProblems, else one."""
    return list(getattr(exc, "problems", None) or [str(exc)])


def run(node_class, args=None):
    """
    Entry point of a node executable: build, spin, shut down.

    The executor is the node's read-only parameter ``executor``: ``events`` (the
    default: rclpy's ``EventsExecutor``, or the SingleThreadedExecutor where rclpy lacks
    it) or ``single`` (the ``SingleThreadedExecutor``), e.g.
    ``ros2 run vessel_control plant_simulator --ros-args -p executor:=single``.

    SIGINT and SIGTERM end the spin, and so does a managed node's ``shutdown`` transition
    (its ``finished``); the node's ``before_exit()``, if it has one, then
    runs while the context is still up (the managed controller takes its ``shutdown``
    transition there and, if it was active, sends its zero wrench). The first of those
    signals also arms a deadline (:mod:`~vessel_control.nodes.stop_deadline`), as does a
    teardown that follows a ``shutdown`` transition: a process not gone ``STOP_DEADLINE``
    s later (the node class's, else 2 s) prints the stack of each thread and ends, with
    128 + the signal's number (1 after a transition).

    Returns the exit status: 0 after a normal shutdown, 1 when the node refuses its
    parameters at start-up (one line per problem on stderr, each naming the node, the
    parameter or file, the value and what to write instead: a missing or unreadable
    ``--params-file``, broken YAML with its line, a file with no section for the node,
    every value out of range or of the wrong type), or the node's own ``exit_status``
    where it has one (the bag recorder's 4 for an incomplete recording).
    """
    name = node_class.NODE_NAME
    problems = _file_problems(sys.argv if args is None else args)
    if problems:
        return _refuse(name, problems)
    # rclpy's own handlers would shut the context down at once, before the node could
    # send anything; these only stop the spin. Installed first, so that a signal while
    # the node is being built (slow on a loaded machine) ends it cleanly once it is.
    stop, wakers = [], []

    def on_signal(signum, frame):
        stop.append(signum)
        for wake in wakers:
            wake()

    for signum in _STOP_SIGNALS:
        signal.signal(signum, on_signal)
    deadline = StopDeadline(name, _STOP_SIGNALS,
                            getattr(node_class, "STOP_DEADLINE", STOP_DEADLINE)).start()
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except (RCLError, ValueError, RuntimeError) as exc:
        # rcl refusing the command line (a -p without :=, an unknown ROS argument).
        return _refuse(name, [f"the ROS arguments were refused: {exc}"])
    node = None
    try:
        node = node_class()
        executor, kind = make_executor(_declare_executor(node))
        priority = _declare_priority(node)
    except STARTUP_ERRORS as exc:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        return _refuse(name, _problems(exc))
    # The events executor supports no guard conditions ("Guard conditions not
    # supported"); it has a wake() of its own.
    wakers.append(executor.wake if kind == "events" else
                  node.create_guard_condition(_keep_awake).trigger)
    # A Python signal handler runs only when the executor's wait returns; a steady
    # timer bounds that to a period on a node without other wall-clock work (a
    # sim-time timer whose /clock has stopped with the simulator).
    node.create_timer(SHUTDOWN_POLL_PERIOD, _keep_awake,
                      clock=Clock(clock_type=ClockType.STEADY_TIME))
    executor.add_node(node)
    _raise_priority(node, priority)
    try:
        # A managed node finalized by a `shutdown` transition ends its executable too.
        while not stop and rclpy.ok() and not getattr(node, "finished", False):
            executor.spin_once(timeout_sec=SHUTDOWN_POLL_PERIOD)
        if not stop and getattr(node, "finished", False):
            linger = time.monotonic() + FINALIZED_LINGER    # let the reply go out
            while not stop and rclpy.ok() and time.monotonic() < linger:
                executor.spin_once(timeout_sec=0.05)
        deadline.arm(stop[0] if stop else None)    # from here on the node is stopping
        if rclpy.ok() and hasattr(node, "before_exit"):
            node.before_exit()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        # The context was shut down from elsewhere while a callback or wait was running.
        if rclpy.ok():
            raise
    finally:
        # Shutting down already: a second SIGINT (a terminal's Ctrl-C reaches the whole
        # process group, and ros2 launch forwards one more) or a SIGTERM must neither
        # interrupt the teardown (a KeyboardInterrupt inside destroy_node(), or a system
        # call of the middleware's cut short by a handler) nor kill the process on its
        # way out, so they stay ignored until it exits. The deadline, armed by the first
        # signal (or now, after a shutdown transition), ends a teardown that hangs.
        for signum in _STOP_SIGNALS:
            signal.signal(signum, signal.SIG_IGN)
        deadline.arm(stop[0] if stop else None)
        # The executor first: an interrupted wait can leave it holding the node's entities,
        # and destroy_node() would then wait for them forever.
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return getattr(node, "exit_status", 0)
