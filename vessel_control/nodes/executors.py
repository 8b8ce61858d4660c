"""
The executors the package's processes spin on, chosen by name.

``"events"`` is rclpy's ``rclpy.experimental.EventsExecutor`` (C++: the middleware's
events go into a queue and each callback is dispatched from it, no wait set rebuilt
per spin); ``"single"`` is rclpy's ``SingleThreadedExecutor``, the fallback, also used
where the events executor is missing (an rclpy older than Jazzy's 7.1). Its limits as
found here are in ``docs/executors.md``.
"""

import io

from vessel_control.core.errors import ParameterError

__all__ = ["DEFAULT_EXECUTOR", "EXECUTORS", "events_executor_available", "make_executor",
           "resolve_executor"]

#: The executor names :func:`make_executor` takes.
EXECUTORS = ("events", "single")
#: The default of ``vessel_control run`` and of the node executables.
DEFAULT_EXECUTOR = "events"


def events_executor_available():
    """Tell whether this rclpy ships ``rclpy.experimental.EventsExecutor``."""
    try:
        from rclpy.experimental import EventsExecutor  # noqa: F401
    except ImportError:
        return False
    return True


def resolve_executor(name):
    """
    Return the executor name that :func:`make_executor` will build for ``name``.

    ``"events"`` falls back to ``"single"`` where rclpy has no events executor.

    Raises
    ------
    ParameterError
        If ``name`` is not one of :data:`EXECUTORS` (naming the parameter ``executor``).

    """
    if name not in EXECUTORS:
        raise ParameterError(f"executor must be one of {', '.join(EXECUTORS)}, got {name!r}")
    if name == "events" and not events_executor_available():
        return "single"
    return name


def _events_executor(context):
    import rclpy
    from rclpy.experimental import EventsExecutor
    try:
        return EventsExecutor(context=context)
    except (io.UnsupportedOperation, AttributeError, ValueError):
        # rclpy's factory first calls faulthandler.enable(), which needs a sys.stderr with
        # a file descriptor (not so under pytest's capture, in a notebook, or with stderr
        # redirected to a Python object). The rest of the factory, without it:
        from rclpy.impl.implementation_singleton import rclpy_implementation
        context = context if context is not None else rclpy.get_default_context()
        executor = rclpy_implementation.EventsExecutor(context)
        context.on_shutdown(executor.wake)
        return executor


def make_executor(name=DEFAULT_EXECUTOR, context=None):
    """
    Build the executor ``name`` (see :data:`EXECUTORS`) on ``context``.

    Parameters
    ----------
    name : {"events", "single"}
        ``"events"``: rclpy's EventsExecutor, or the SingleThreadedExecutor where this
        rclpy lacks it.
    context : rclpy.context.Context, optional
        The default context when None.

    Returns
    -------
    (executor, str)
        The executor and the name of what was built.

    """
    resolved = resolve_executor(name)
    if resolved == "events":
        return _events_executor(context), resolved
    from rclpy.executors import SingleThreadedExecutor
    return SingleThreadedExecutor(context=context), resolved
