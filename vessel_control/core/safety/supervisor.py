"""
The fail-safe rules around a control law, on time-stamped inputs (no ROS).

A controller node receives odometry and reference horizons as they come, out of order or stale
at times, and must decide at every cycle whether to command, to send a zero wrench or to wait.
:class:`ControlSupervisor` holds those rules and the law's inputs; the node only converts
messages and publishes what :class:`Decision` says.

The rules, each measured in docs/failsafes.md: an input no newer than one already used is
ignored and counted; once the law has commanded, a cycle whose inputs are older than
``state_timeout``, whose odometry no held reference covers, or whose step fails or gives
non-finite values answers with a zero wrench, z and K_hat held (neither integrated nor reset)
until fresh data come; before its first command it sends nothing. Per odometry (lockstep, or an
event-driven realtime controller) the law steps once per odometry and answers with its stamp,
the same odometry again getting the same answer; on a timer, :meth:`ControlSupervisor.tick`
steps with the latest odometry at the caller's clock. A vessel that restarted (time going back,
or the state jumping, by :class:`~vessel_control.core.safety.rules.RestartRule`) resets the law
once a second odometry confirms it, never on one stray message; a start that joins a running
vessel is bumpless (:mod:`vessel_control.core.safety.bumpless`).

Stamps are integer nanoseconds.
"""

from collections import deque

import numpy as np

from vessel_control.core.errors import VesselControlError
from vessel_control.core.reference.grid import grid_ns, unwrap_yaw
from vessel_control.core.safety.bumpless import actuator_limits, Blend, start_law, StartRule
from vessel_control.core.safety.rules import (COMMAND, Decision, IGNORE, NOTHING, REPEAT,
                                              RestartRule, WAIT, ZERO)

__all__ = ["ControlSupervisor", "REFERENCES_HELD"]

#: Reference horizons held for looking up the sample of an odometry's stamp.
REFERENCES_HELD = 10


class ControlSupervisor:
    """
    Runs ``law`` (a core controller with ``step`` and ``reset``) under the fail-safe rules.

    Parameters
    ----------
    law : AdaptiveController or LinearizingController
        The law; its ``state`` (for O) is saved before each step and restored if the
        step fails.
    state_timeout : float
        Age (s) beyond which an input is stale (inf disables the check).
    lockstep : bool
        Lockstep (True) or realtime.
    per_odometry : bool, optional
        Step once per odometry (the default in lockstep) or on :meth:`tick`.
    restart_rule : RestartRule, optional
        When an odometry reveals a restart of the vessel (the default rule by default).
    start_rule : StartRule, optional
        When a start joins a running vessel, and how it continues from its command (the
        default rule by default).

    """

    def __init__(self, law, state_timeout, lockstep, per_odometry=None, restart_rule=None,
                 start_rule=None):
        self.law = law
        self.state_timeout = state_timeout
        self.lockstep = lockstep
        self.per_odometry = lockstep if per_odometry is None else per_odometry
        self.restart_rule = RestartRule() if restart_rule is None else restart_rule
        self.start_rule = StartRule() if start_rule is None else start_rule
        # The next step is a start (bumpless if it joins a running vessel); the last
        # command heard from another commander, (stamp, tau); the blend in progress.
        self._start_pending, self._heard, self._blend = True, None, None
        #: Resets of the law after an odometry revealed a restart of the vessel.
        self.restarts = 0
        self._references = deque(maxlen=REFERENCES_HELD)
        self.clear_inputs()
        self.commanded = False
        #: Why zero wrenches are being sent, or None while commanding.
        self.holding = None
        #: Control steps taken.
        self.steps = 0
        #: Inputs ignored for a stamp older than, or equal to, one already used.
        self.out_of_order = 0
        #: Cycles answered with a zero wrench.
        self.zero_wrench_cycles = 0
        #: Steps that found no held reference covering the odometry's stamp.
        self.missing_reference = 0

    def clear_inputs(self):
        """Forget every held input and stamp (after a backward jump of the clock)."""
        self._references.clear()
        self._rewound = deque(maxlen=REFERENCES_HELD)   # references from before "in use"
        self.reference_ns = None         # newest accepted reference's stamp
        self._used_reference_ns = None   # stamp of the reference of the last step
        self._forget_odometry()

    def _forget_odometry(self):
        self.odometry_ns = None          # newest accepted odometry's stamp
        self._yaw = None
        self._latest = None
        self._pending = None
        self.answered_ns = None
        self._previous = None            # (stamp, eta, nu) of the newest accepted odometry
        self._suspect = None             # an odometry that looked like a restart, and why

    def reset(self, keep_references=False):
        """Reset the law to its initial state and forget every input (or the odometry only)."""
        self.law.reset()
        self._start_pending, self._heard = False, None   # a fresh start: the law's own
        self._end_blend()
        if keep_references:
            self._forget_odometry()
        else:
            self.clear_inputs()

    def restart(self, keep_state):
        """
        Start commanding afresh, as a managed controller's ``activate`` does.

        The law starts from its initial state (z = 0, K_hat(0)), or from its state as held
        when ``keep_state``. Odometry held from before is forgotten and, as at start,
        nothing is sent before the first command; the references are kept (the plan has
        not changed) and so are the stamps answered, so that older inputs stay ignored.
        """
        if not keep_state:
            self.law.reset()
        self.pause()
        self._start_pending = not keep_state

    def heard_command(self, stamp, tau):
        """
        Take a command heard on the vessel's command topic (``stamp`` ns, body ``tau``).

        Only those before this supervisor's own first command since its start count: the
        last of them is what the vessel is getting when a start joins it.
        """
        if not self.commanded:
            self._heard = (int(stamp), np.array(tau, dtype=float))

    @property
    def blending(self):
        """Return the :class:`Blend` of a bumpless start in progress, or None."""
        return self._blend

    def _end_blend(self):
        self._blend = None
        if hasattr(self.law, "adapting"):
            self.law.adapting = True

    def pause(self):
        """
        Stop commanding, as a managed controller's ``deactivate`` does: z and K_hat held.

        The odometry held is forgotten, so that no reference arriving later steps the law
        for it; :meth:`restart` commands again.
        """
        self._forget_held_odometry()
        self._previous = self._suspect = None   # the vessel moves meanwhile: no restart
        self.commanded = False
        self.holding = None
        self._end_blend()

    def next_stamp(self, period_ns):
        """
        Return the stamp (ns) of the odometry after the last answered one, or None.

        In lockstep the plant takes only a command stamped like the odometry it waits for,
        which, once the last answer has reached it, is the next on its grid of ``period_ns``
        (``grid_ns``): a zero wrench that must stop it carries that stamp.
        """
        if self.answered_ns is None:
            return None
        return grid_ns(round(self.answered_ns / period_ns) + 1, period_ns)

    @property
    def references_held(self):
        """How many reference horizons are held."""
        return len(self._references)

    # --- inputs -----------------------------------------------------------------------
    def add_reference(self, reference):
        """
        Hold a :class:`~vessel_control.core.reference.grid.SampledReference`; a Decision.

        In lockstep an odometry waiting for a reference is answered now.
        """
        stamp = reference.first_ns
        used = self._used_reference_ns
        if used is not None and (used - stamp) * 1e-9 > self.restart_rule.backward_time:
            # Perhaps a time base started again with a restarted vessel (the generator may
            # hear of it first): kept aside for a restart that the odometry confirms.
            self._rewound.append(reference)
        if any(held.first_ns == stamp for held in self._references):
            return self._ignore(f"stamp {stamp * 1e-9:.9f} s is already held")
        if used is not None and stamp < used:
            return self._ignore(f"stamp {stamp * 1e-9:.9f} s is older than the reference in use")
        self._add_held(reference)
        if self._pending is not None:
            return self._answer_pending()
        return Decision(NOTHING)

    def _add_held(self, reference):
        stamp = reference.first_ns
        self._references.append(reference)
        self.reference_ns = stamp if self.reference_ns is None else max(self.reference_ns, stamp)

    def add_odometry(self, stamp, eta, nu):
        """Take a measured state (``eta`` Earth pose, ``nu`` body velocity); a Decision."""
        restarted = self.restart_rule.check(self._previous, stamp, eta)
        if restarted is None:
            self._suspect = None
            return self._add_odometry(stamp, eta, nu)
        suspect, self._suspect = self._suspect, (stamp, np.asarray(eta, dtype=float),
                                                 np.asarray(nu, dtype=float), restarted)
        if suspect is None or self.restart_rule.check(suspect[0:3], stamp, eta) is not None:
            return self._ignore(f"{restarted}; a restart of the vessel if the next odometry "
                                f"agrees")
        # Two odometries that agree with each other and not with the past: a restart.
        self._suspect = None
        self.restarts += 1
        back = stamp <= self._previous[0]
        rewound = list(self._rewound) if back else []
        self.reset(keep_references=not back)
        for reference in rewound:        # the new time base's, heard before the odometry's
            self._add_held(reference)
        decision = self._add_odometry(stamp, eta, nu)
        decision.restarted = suspect[3]
        return decision

    def _add_odometry(self, stamp, eta, nu):
        if self.per_odometry and self.answered_ns is not None:
            if stamp == self.answered_ns:
                # Answered already (the plant re-sends until it hears): the same answer.
                self.out_of_order += 1
                return Decision(REPEAT, stamp)
            if stamp < self.answered_ns:
                return self._ignore(f"stamp {stamp * 1e-9:.9f} s is older than the last "
                                    f"answered one")
        if self._pending is not None and self._pending[0] == stamp:
            self.out_of_order += 1
            return Decision(NOTHING)   # the same odometry again while waiting for a reference
        if self.odometry_ns is not None and stamp <= self.odometry_ns:
            return self._ignore(f"stamp {stamp * 1e-9:.9f} s is not newer than the last one, "
                                f"{self.odometry_ns * 1e-9:.9f} s")
        self.odometry_ns = stamp
        eta = np.array(eta, dtype=float)
        # Keep the measured yaw continuous, as the plant's own, across +-pi.
        self._yaw = eta[2] if self._yaw is None else unwrap_yaw(self._yaw, eta[2])
        eta[2] = self._yaw
        self._previous = (stamp, eta, nu)
        if self.per_odometry:
            self._pending = (stamp, eta, nu)
            return self._answer_pending()
        self._latest = (stamp, eta, nu)
        return Decision(NOTHING)

    def source_lost(self, now, detail):
        """
        Take the loss of the odometry's publisher at ``now`` (ns): a zero wrench, a Decision.

        The odometry held is forgotten, so that no cycle steps the law on it again; the
        law resumes, z and K_hat held, on the next odometry (a restarted source's, which
        the restart rule then judges). Nothing is sent before the first command.
        """
        self._forget_held_odometry()
        if not self.commanded:
            return Decision(NOTHING)
        return self._zero(now, "odometry publisher gone", detail)

    def _forget_held_odometry(self):
        """Forget the odometry held; one awaiting its reference, never answered, comes again."""
        if self._pending is not None:    # its stamp unused: the lockstep plant resends it
            self._pending, self.odometry_ns = None, self.answered_ns
        self._latest = None

    def _ignore(self, detail):
        self.out_of_order += 1
        return Decision(IGNORE, detail=detail)

    # --- stepping ---------------------------------------------------------------------
    def _stale(self, now):
        """``(status, detail)`` if the inputs are too old at ``now`` (ns) to command."""
        timeout = self.state_timeout
        if self._latest is not None:
            age = (now - self._latest[0]) * 1e-9
            if age > timeout:
                return (f"odometry older than state_timeout {timeout:g} s",
                        f"the latest odometry is {age:.3f} s old")
        age = (now - self.reference_ns) * 1e-9
        if age > timeout:
            return (f"reference older than state_timeout {timeout:g} s",
                    f"the latest reference is {age:.3f} s old")
        return None

    def _reference_at(self, stamp):
        """``(sample, reference stamp)`` of the newest reference covering ``stamp``."""
        for reference in reversed(self._references):
            if reference.covers(stamp):
                return reference.sample(stamp), reference.first_ns
        return None, None

    def _answer_pending(self):
        stamp, eta, nu = self._pending
        if not self._references:
            return Decision(WAIT, detail="waiting for the first reference")
        stale = self._stale(stamp)
        if stale is not None:
            self._pending, self.answered_ns = None, stamp
            return self._zero(stamp, *stale)
        sample, reference_ns = self._reference_at(stamp)
        if sample is None:
            self.missing_reference += 1
            return Decision(WAIT, detail=f"no reference covers t = {stamp * 1e-9:.3f} s yet; "
                                         f"waiting for one", warn=True)
        self._pending, self.answered_ns = None, stamp
        return self._step(stamp, eta, nu, sample, reference_ns)

    def watchdog(self, now):
        """
        Realtime, stepping per odometry: a zero wrench at ``now`` (ns) if the odometry is stale.

        Sends nothing before the first command, and nothing while the odometry is fresh
        (the steps answer it).
        """
        if not self.commanded or self.odometry_ns is None:
            return Decision(NOTHING)
        age = (now - self.odometry_ns) * 1e-9
        if age > self.state_timeout:
            return self._zero(now, f"odometry older than state_timeout {self.state_timeout:g} s",
                              f"the latest odometry is {age:.3f} s old")
        return Decision(NOTHING)

    def tick(self, now):
        """Realtime control cycle at ``now`` (ns) with the latest odometry; a Decision."""
        if self._latest is None or not self._references:
            missing = "odometry" if self._latest is None else "reference"
            if self.commanded:
                reason = f"no {missing} received since the last reset"
                return self._zero(now, reason, reason)
            return Decision(WAIT, detail=f"waiting for {missing}")
        stamp, eta, nu = self._latest
        stale = self._stale(now)
        if stale is not None:
            if self.commanded:
                return self._zero(now, *stale)
            return Decision(WAIT, detail=f"{stale[1]}; not commanding", warn=True)
        sample, reference_ns = self._reference_at(stamp)
        if sample is None:
            self.missing_reference += 1
            detail = f"no reference covers the odometry of t = {stamp * 1e-9:.3f} s"
            if self.commanded:
                return self._zero(now, "no reference covers the odometry's stamp", detail)
            return Decision(WAIT, detail=f"{detail}; not commanding", warn=True)
        return self._step(now, eta, nu, sample, reference_ns)

    def _zero(self, stamp, status, detail):
        """Decide a zero wrench stamped ``stamp``; z and K_hat are left untouched."""
        self.zero_wrench_cycles += 1
        starts = self.holding is None
        self.holding = status
        return Decision(ZERO, stamp, status=status, detail=detail, starts_outage=starts)

    def _step(self, stamp, eta, nu, sample, reference_ns):
        law = self.law
        before = getattr(law, "state", None)
        try:
            initial = None
            if self._start_pending:
                self._start_pending = False
                initial = start_law(law, self.start_rule, stamp, eta, nu, sample, self._heard,
                                    self.lockstep)
            out = law.step(eta, nu, *sample, stamp=stamp * 1e-9)
        except VesselControlError as exc:
            return self._zero(stamp, "the control step failed", f"control step failed: {exc}")
        if initial is not None:
            # What z could not carry (22), faded out; z and K_hat only leak meanwhile.
            self._blend = Blend(initial[0] - out.tau, stamp, self.start_rule.blend_time,
                                actuator_limits(law))
        if self._blend is not None:
            out.tau = self._blend.apply(out.tau, stamp)
            if self._blend.done(stamp):
                self._end_blend()
        after = getattr(law, "state", None)
        values = (out.tau, out.e, out.e_dot, out.s, out.z, out.k_hat, sample[0])
        if after is not None:
            values += (after.z, after.k_hat)
        # One isfinite over all of them (a call per array costs more than the check).
        if not np.isfinite(np.concatenate(values, axis=None)).all():
            if before is not None:
                law.state = before
            return self._zero(stamp, "the control step gave non-finite values",
                              f"control step gave a non-finite command {out.tau}; state "
                              f"restored")
        resumed, self.holding = self.holding, None
        self.steps += 1
        self.commanded = True
        self._used_reference_ns = reference_ns
        return Decision(COMMAND, stamp, output=out, eta_d=sample[0], resumed=resumed,
                        started_from=None if initial is None else initial[1])
