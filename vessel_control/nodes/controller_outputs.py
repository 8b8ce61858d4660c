"""
What ``adaptive_controller`` sends besides its command, and its zero wrench on stopping.

:class:`ControllerOutputs` is a part of the node class
(:class:`~vessel_control.nodes.adaptive_controller.AdaptiveControllerNode`): the command of
a control step goes out first, from the node's ``_act``; what follows it, the internals of
the step, the log lines of a start or a resumption and the diagnostics, is built here.
"""

import numpy as np
from rclpy.duration import Duration

from vessel_control.messages.build import vector_to_wrench

__all__ = ["ControllerOutputs", "SHUTDOWN_ACK_TIMEOUT"]

#: How long (s) a zero wrench waits for the subscribers to acknowledge it.
SHUTDOWN_ACK_TIMEOUT = 1.0
_ZERO = np.zeros(3)


class ControllerOutputs:
    """
    The internals, logs and stopping wrench of the controller (a part of its node class).

    Uses the node's ``settings``, ``_supervisor``, ``_cmd_pub``, ``_internals_pub``,
    ``_internals`` (an :class:`~vessel_control.messages.build.InternalsMessage`),
    ``_internals_bytes``, ``_achieved``, ``_diagnostics``, ``_active`` and ``_answer``.
    """

    def _internals_of(self, decision):
        """Say what a command's decision says; return its internals, ``(publisher, bytes)``."""
        if decision.started_from is not None:
            blend = self._supervisor.blending
            self.get_logger().info(
                f"joined a running vessel: the first command continues from "
                f"{decision.started_from} (z from (22), K_hat(0)"
                + ("" if blend is None else
                   f"; the rest faded out over {blend.duration:g} s, z and K_hat only "
                   f"leaking meanwhile") + ")")
        if decision.resumed is not None:
            self.get_logger().info(f"fresh data again ({decision.resumed} before); "
                                   f"commanding, with z and K_hat as held")
        self._diagnostics.update("ok", "commanding")
        out, stamp = decision.output, decision.stamp
        values = {"e": out.e, "e_dot": out.e_dot, "s": out.s, "eta_d": decision.eta_d,
                  "z": out.z, "k_hat": out.k_hat}
        # Published as serialized bytes (messages.cdr): the same messages as
        # InternalsMessage.build and vector_to_wrench give, without rclpy's conversion.
        position = np.concatenate([values[name] for name in self._internals.names],
                                  axis=None).tolist()
        if self._achieved is not None:
            self._achieved.sent(stamp, out.tau)
        return self._internals_pub, self._internals_bytes.serialize(stamp, position)

    def _make_safe(self, reason):
        """Send one zero wrench, wait (bounded) for its subscribers to have it; stop commanding."""
        self._active = False
        self._answer = ()
        settings, stamp = self.settings, self.get_clock().now().nanoseconds
        if settings is not None and settings.mode == "lockstep" and self._supervisor is not None:
            # The lockstep plant takes only the answer to the odometry it waits for; stamped
            # with the clock, the zero wrench would be ignored and the last command held.
            stamp = self._supervisor.next_stamp(1e9 / settings.rate_hz) or stamp
        frame = (settings.body_frame_id if settings is not None
                 else self.get_parameter("body_frame_id").value)
        self._cmd_pub.publish(vector_to_wrench(_ZERO, stamp, frame))
        self._cmd_pub.wait_for_all_acked(Duration(seconds=SHUTDOWN_ACK_TIMEOUT))
        self.get_logger().info(f"{reason}: sent a zero wrench (t = {stamp * 1e-9:.3f} s)")
