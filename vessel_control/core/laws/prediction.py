"""
Controller O's surface predicted over the loop delay, from the commands in flight (no ROS).

With a known loop delay D (``gains.loop_delay``) a command computed from the state
measured at ``stamp`` acts only from ``stamp + D``; the commands sent during the last D
seconds act before it. The implicit step is solved for the surface it will meet then: a
Smith predictor on s (:meth:`~vessel_control.core.laws.adaptive.AdaptiveController.
step_values`).
"""

__all__ = ["predicted_surface"]


def predicted_surface(sent, delay, inertia, s, stamp):
    """
    Predict s at ``stamp + delay``, when the command computed now starts to act.

    Each command of ``sent`` (a deque of ``(stamp_j, (u0, u1, u2))``, oldest first, in the
    Earth frame) moves s at the rate ``u / J_i`` (``inertia``: ``model_inertia``, else
    ``nominal_inertia``; ``u = tau_n + k_I sigma[z / z_k]`` is the command beyond what the
    integral term holds against the disturbance, ``tau_n + d_hat`` with the disturbance
    observer), for the part of its action that falls
    in ``[stamp, stamp + delay)``. Command j acts from ``stamp_j + delay`` until the next
    one does. Commands replaced before that window opens are dropped from ``sent``.
    """
    while len(sent) > 1 and sent[1][0] + delay <= stamp:
        sent.popleft()                      # replaced before the window opens
    horizon = stamp + delay
    m0, m1, m2 = inertia
    p0, p1, p2 = s
    for j, (sent_at, (u0, u1, u2)) in enumerate(sent):
        start = max(sent_at + delay, stamp)
        end = min(sent[j + 1][0] + delay if j + 1 < len(sent) else horizon, horizon)
        if end > start:
            span = end - start
            p0, p1, p2 = p0 + span * u0 / m0, p1 + span * u1 / m1, p2 + span * u2 / m2
    return p0, p1, p2
