"""
The run's spin loops: lockstep to the last step, realtime over the duration, and the drain.

In lockstep the executor runs every callback until each vessel's recorder has the last
step; a steady timer ends each period of :data:`PROGRESS_PERIOD` so that, between
periods, progress is reported and the run is checked: a plant stopped on a non-finite
state, a controller that no longer answers (:data:`MAX_LOCKSTEP_TIMEOUTS` steps on the
plant's timeout) or no step for :data:`STALL_TIMEOUT` end it with a RuntimeError. The
loop's step counter is the single plant's, or a fleet's lockstep clock's.

In realtime it spins until every vessel's commands cover the duration, within
:data:`REALTIME_GRACE` more.

Either loop also ends, at its next look, once its ``stop``
(:class:`~vessel_control.runner.stop.RunStop`) is set; it then returns False, and
:func:`recorded_rows` or :func:`realtime_rows` give the rows of what ran.
"""

import time

__all__ = ["MAX_LOCKSTEP_TIMEOUTS", "PROGRESS_PERIOD", "REALTIME_GRACE",
           "SPREAD_STARTUP_TIMEOUT", "STALL_TIMEOUT",
           "drain", "realtime_rows", "recorded_rows", "settle", "spin_lockstep",
           "spin_realtime"]

#: A lockstep run that makes no progress for this long (wall s) has stalled.
STALL_TIMEOUT = 10.0
#: A group of a fleet spread over processes waits this long (wall s) for its first step:
#: the other groups' processes start, import and discover each other meanwhile.
SPREAD_STARTUP_TIMEOUT = 60.0
#: Lockstep: a run whose plant had to step this many times without an answer is abandoned.
MAX_LOCKSTEP_TIMEOUTS = 3
#: Realtime: extra wall time allowed, beyond the duration, for start-up and the last step.
REALTIME_GRACE = 10.0
#: Wall seconds the lockstep loop spins between looks at its progress.
PROGRESS_PERIOD = 0.1


def _stopped(stop):
    return stop is not None and stop.is_set()


def settle(executor, seconds=0.2):
    """Spin for ``seconds`` of wall time: let what is in flight arrive."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)


def spin_lockstep(executor, vessels, clock, last_stamp, steps, progress=None, impaired=False,
                  stop=None):
    """
    Spin a lockstep run until every vessel's step ``last_stamp`` (ns) is recorded.

    Parameters
    ----------
    executor : rclpy.executors.Executor
        Spins every node of the run.
    vessels : list of Vessel
        The run's vessels, built.
    clock : LockstepClockNode or None
        A fleet's shared clock; None where the single vessel's plant is its own clock.
    last_stamp : int
        The stamp (ns) of the run's last step.
    steps : int
        The run's steps, for the fraction reported to ``progress``.
    progress : callable, optional
        Called with the fraction done, now and then.
    impaired : bool
        The single vessel's link is impaired: the last step's odometry may never reach
        the controller, so the run ends on the plant's last state, and the plant is then
        taken off the executor while the answers in flight come in.
    stop : RunStop, optional
        Ends the loop at its next look once set.

    Returns
    -------
    bool
        True when the last step was recorded, False when ``stop`` ended the run.

    Raises
    ------
    RuntimeError
        If a plant stopped on a non-finite state, a controller no longer answers or the
        run stalled.

    """
    from rclpy.clock import Clock, ClockType
    from rclpy.task import Future

    period = [Future()]
    done = Future()
    recorded = []

    def end_period():
        if not period[0].done():
            period[0].set_result(None)

    def one_recorded():
        # Each vessel's recorder has its last step: the run is done with the last of them.
        recorded.append(None)
        if len(recorded) == len(vessels) and not done.done():
            done.set_result(None)
            end_period()
    # The executor runs every callback until the period's future is done: by a steady
    # timer, or at once when the last step is recorded. (The events executor's
    # spin_until_future_complete does not return at its timeout while callbacks keep
    # coming; the timer ends each period on both executors.) Between periods, progress,
    # the checks and the stop.
    for vessel in vessels:
        vessel.recorder.step_recorded(last_stamp, on_done=one_recorded, state_only=impaired)
    recorder = vessels[0].recorder
    timer = recorder.create_timer(PROGRESS_PERIOD, end_period,
                                  clock=Clock(clock_type=ClockType.STEADY_TIME))
    single = vessels[0].namespace is None
    # A group of a fleet spread over processes: the clock is elsewhere, or waits for
    # vessels elsewhere. Their processes may come up later than this one's.
    spread = not single and (clock is None or len(clock.clock.members) > len(vessels))
    stepper = clock if clock is not None else vessels[0].plant

    def finished():
        # The clock also serves the vessels elsewhere: it stays until all of them have
        # answered the last step (it then advances past it).
        return done.done() and not (spread and clock is not None and clock.step_index <= steps)
    try:
        if _stopped(stop):
            return False                    # before its first step
        first_step = stepper.step_index
        last_step, last_change = -1, time.perf_counter()
        while not finished():
            executor.spin_until_future_complete(period[0], timeout_sec=2 * PROGRESS_PERIOD)
            period[0] = Future()
            if _stopped(stop):
                return False
            if stepper.step_index != last_step:
                last_step, last_change = stepper.step_index, time.perf_counter()
                if progress is not None:
                    progress(min(last_step / steps, 1.0))
                continue
            for vessel in vessels:
                _check_plant(vessel, single)
            allowed = (SPREAD_STARTUP_TIMEOUT if spread and stepper.step_index == first_step
                       else STALL_TIMEOUT)
            if time.perf_counter() - last_change > allowed:
                raise RuntimeError(_stall_message(stepper, single, allowed))
        if impaired:
            # The plant stops stepping (its counts are the run's); the controller's
            # answers in flight come in.
            executor.remove_node(vessels[0].plant)
            settle(executor)
        return True
    finally:
        recorder.destroy_timer(timer)


def _check_plant(vessel, single):
    """Raise RuntimeError if the vessel's plant stopped or its controller no longer answers."""
    plant = vessel.plant
    of = "" if single else f" of {vessel.name}"
    if not plant.running:
        raise RuntimeError(
            f"unhealthy run: the plant{of} stopped on a non-finite state after "
            f"t = {plant.time:.3f} s (step {plant.step_index}); no metrics")
    if plant.lockstep_timeouts >= MAX_LOCKSTEP_TIMEOUTS:
        raise RuntimeError(
            f"unhealthy run: the controller{of} stopped answering the odometry "
            f"({'the' if single else 'its'} plant stepped {plant.lockstep_timeouts} times on "
            f"its lockstep timeout, at t = {plant.time:.3f} s); see its warnings above; "
            f"no metrics")


def _stall_message(stepper, single, allowed):
    if single:
        waiting = stepper.waiting_for()
        return (f"the lockstep run stalled at t = {stepper.time:.3f} s "
                f"(step {stepper.step_index}): no step for {allowed:g} s"
                + (f", waiting for {waiting}" if waiting else ""))
    if not hasattr(stepper, "clock"):
        # A group whose fleet's clock is in another process.
        return (f"the lockstep fleet stalled at step {stepper.step_index} of "
                f"{stepper.get_namespace().strip('/')}: no /clock advance for {allowed:g} s "
                f"from the fleet's lockstep clock (in another process)")
    return (f"the lockstep fleet stalled at step {stepper.step_index} (waiting for "
            f"{', '.join(stepper.clock.pending) or 'no vessel'}): no step for "
            f"{allowed:g} s")


def spin_realtime(executor, vessels, duration, progress=None, stop=None):
    """
    Spin a realtime run until every vessel's commands cover ``duration`` seconds.

    Parameters
    ----------
    executor : rclpy.executors.Executor
        Spins every node of the run.
    vessels : list of Vessel
        The run's vessels, built.
    duration : float
        Simulated (here wall-clock) time (s) the commands must cover.
    progress : callable, optional
        Called with the fraction done, every 5 %.
    stop : RunStop, optional
        Ends the loop at its next look once set.

    Returns
    -------
    bool
        True when the duration was covered, False when ``stop`` ended the run.

    Raises
    ------
    RuntimeError
        If the commands do not cover the duration within :data:`REALTIME_GRACE` more.

    """
    deadline = time.monotonic() + duration + REALTIME_GRACE
    span_ns = int(round(duration * 1e9))
    noun = "run" if len(vessels) == 1 and vessels[0].namespace is None else "fleet"
    reported = -1
    if _stopped(stop):
        return False                        # before its first step

    def covered(vessel):
        stamps = vessel.recorder.command_stamps()
        return (stamps[-1] - stamps[0]) / span_ns if stamps else 0.0
    while True:
        executor.spin_once(timeout_sec=0.05)
        if _stopped(stop):
            return False
        done = min(covered(vessel) for vessel in vessels)
        if progress is not None and int(done * 20) != reported:
            reported = int(done * 20)
            progress(min(done, 1.0))
        if done >= 1.0:
            break
        if time.monotonic() > deadline:
            raise RuntimeError(f"the realtime {noun} did not cover {duration:g} s of commands "
                               f"within {duration + REALTIME_GRACE:g} s")
    # Let the internals of the last commands arrive.
    settle(executor)
    return True


def recorded_rows(recorder, grid):
    """
    Return the stamps (ns) of ``grid`` a lockstep run recorded, state included, in order.

    The steps of a run stopped early: from the first, up to the first missing.
    """
    rows = []
    for stamp in grid:
        if not recorder.has_step(stamp, with_state=True):
            break
        rows.append(stamp)
    return rows


def realtime_rows(recorder, duration=None):
    """
    Return the rows of a realtime run: ``(stamps, origin)``, in ns.

    From the first command to the first at or past ``duration`` seconds after it (to the
    last, for a run stopped early: ``duration`` None), those whose step is recorded.
    """
    stamps = recorder.command_stamps()
    if not stamps:
        return [], 0
    origin = stamps[0]
    if duration is None:
        end = stamps[-1]
    else:
        span_ns = int(round(duration * 1e9))
        end = next(s for s in stamps if s - origin >= span_ns)   # the first step at or past it
    return [s for s in stamps if s <= end and recorder.has_step(s)], origin


def drain(executor, bag_recorder, quiet=0.3, limit=10.0):
    """Spin until the bag recorder has heard nothing new for ``quiet`` wall seconds."""
    last, since, deadline = -1, time.monotonic(), time.monotonic() + limit
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
        total = sum(bag_recorder.received.values())
        if total != last:
            last, since = total, time.monotonic()
        elif time.monotonic() - since >= quiet:
            return
