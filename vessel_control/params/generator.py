"""The trajectory generator's parameters, its validated settings and the trajectory."""

from dataclasses import dataclass
import math

from vessel_control.core.errors import ParameterError
from vessel_control.core.reference.trajectories import (EllipseTrajectory, RestToRestTrajectory,
                                                        StationKeepingTrajectory,
                                                        TranslatedTrajectory)
from vessel_control.core.validate import NON_NEGATIVE, POSITIVE
from vessel_control.params.schema import checked_values, frame_names, named, spec

__all__ = ["GENERATOR_NODE", "GENERATOR_PARAMETERS", "GeneratorSettings", "START_MODES",
           "TRAJECTORY_TYPES", "default_path_duration", "generator_settings",
           "trajectory_from_parameters"]

GENERATOR_NODE = "trajectory_generator"
TRAJECTORY_TYPES = ("ellipse", "rest_to_rest", "station_keeping")
START_MODES = ("first_tick", "absolute")

GENERATOR_PARAMETERS = (
    spec("trajectory.type", "ellipse", "desired trajectory", choices=TRAJECTORY_TYPES,
         read_only=True),
    # The parameters of the trajectory itself may change while running (same time base).
    spec("trajectory.ellipse.semi_axis_x", 10.0, "semi-axis along x (m)"),
    spec("trajectory.ellipse.semi_axis_y", 15.0, "semi-axis along y (m)"),
    spec("trajectory.ellipse.angular_rate", 0.2, "angular rate along the ellipse (rad/s)"),
    spec("trajectory.ellipse.yaw_rate", 0.2, "yaw rate of the reference (rad/s)"),
    spec("trajectory.ellipse.initial_yaw", math.pi / 2.0, "reference yaw at t = 0 (rad)"),
    spec("trajectory.ellipse.center", [0.0, 0.0], "centre [x, y] (m)", length=2),
    spec("trajectory.rest_to_rest.eta_start", [0.0, 0.0, 0.0],
         "start pose [x (m), y (m), psi (rad)]", length=3),
    spec("trajectory.rest_to_rest.eta_final", [10.0, 15.0, 0.0],
         "final pose [x (m), y (m), psi (rad)]", length=3),
    spec("trajectory.rest_to_rest.t_start", 0.0, "start of the manoeuvre (s, trajectory time)"),
    spec("trajectory.rest_to_rest.t_final", 15.0, "end of the manoeuvre (s, trajectory time)"),
    spec("trajectory.station_keeping.eta_hold", [0.0, 0.0, 0.0],
         "pose to hold [x (m), y (m), psi (rad)]", length=3),
    spec("offset", [0.0, 0.0],
         "translation [x, y] (m) of the whole trajectory in frame_id: a fleet vessel's own "
         "copy of the reference", length=2, read_only=True),
    spec("start_mode", "first_tick",
         "first_tick: trajectory time 0 is start_time seconds after the first tick (the "
         "first /clock message with use_sim_time); absolute: trajectory time 0 is the ROS "
         "time start_time", choices=START_MODES, read_only=True),
    spec("start_time", 0.0, "delay after the first tick, or absolute ROS time (s)", NON_NEGATIVE,
         read_only=True),
    spec("publish_rate_hz", 10.0, "rate at which a horizon of reference points is published",
         POSITIVE, read_only=True),
    spec("sample_rate_hz", 100.0,
         "spacing of the reference points (Hz); equal to the plant's rate_hz, the points "
         "fall on the odometry stamps in lockstep", POSITIVE, read_only=True),
    spec("horizon", 0.3,
         "how far ahead of its tick each published horizon reaches (s); must exceed the "
         "publish period", POSITIVE, read_only=True),
    spec("frame_id", "odom", "Earth-fixed frame of the reference", read_only=True),
    spec("child_frame_id", "base_link", "the vessel's body frame (joint name)",
         read_only=True),
    spec("path.duration", 0.0,
         "length of the published nav_msgs/Path (s); 0 for one lap of the ellipse or the "
         "whole rest-to-rest manoeuvre", NON_NEGATIVE, read_only=True),
    spec("path.sample_rate_hz", 10.0, "pose spacing of the published path (Hz)", POSITIVE,
         read_only=True),
)


@dataclass(frozen=True)
class GeneratorSettings:
    """Everything the trajectory generator needs, validated."""

    trajectory: object
    start_mode: str
    start_time: float
    publish_rate_hz: float
    sample_rate_hz: float
    horizon: float
    frame_id: str
    child_frame_id: str
    path_duration: float
    path_sample_rate_hz: float


def trajectory_from_parameters(values):
    """Build the trajectory named by ``trajectory.type``, from checked generator values."""
    kind = values["trajectory.type"]
    prefix = f"trajectory.{kind}."
    with named(prefix):
        if kind == "ellipse":
            return EllipseTrajectory(
                values[prefix + "semi_axis_x"], values[prefix + "semi_axis_y"],
                values[prefix + "angular_rate"], values[prefix + "yaw_rate"],
                values[prefix + "initial_yaw"], values[prefix + "center"])
        if kind == "rest_to_rest":
            return RestToRestTrajectory(
                eta_final=values[prefix + "eta_final"], t_final=values[prefix + "t_final"],
                eta_start=values[prefix + "eta_start"], t_start=values[prefix + "t_start"])
        if kind == "station_keeping":
            return StationKeepingTrajectory(values[prefix + "eta_hold"])
    raise ParameterError(f"trajectory.type must be one of {TRAJECTORY_TYPES}, got {kind!r}")


def default_path_duration(trajectory):
    """Return the span of the 'whole reference' drawn as a path (s)."""
    if isinstance(trajectory, EllipseTrajectory):
        rate = abs(trajectory.angular_rate)
        return 2.0 * math.pi / rate if rate > 0.0 else 0.0
    if isinstance(trajectory, RestToRestTrajectory):
        return max(trajectory.t_final, 0.0)
    return 0.0


def generator_settings(values):
    """:class:`GeneratorSettings` from a mapping of generator parameter values."""
    v = checked_values(GENERATOR_PARAMETERS, values)
    frame_names(v, "frame_id", "child_frame_id")
    trajectory = trajectory_from_parameters(v)
    if not v["horizon"] > 1.0 / v["publish_rate_hz"]:
        raise ParameterError(
           f"horizon must exceed the publish period 1/publish_rate_hz = "
           f"{1.0 / v['publish_rate_hz']:g} s, got {v['horizon']:g} s")
    path_duration = v["path.duration"] or default_path_duration(trajectory)
    if any(v["offset"]):
        trajectory = TranslatedTrajectory(trajectory, v["offset"])
    return GeneratorSettings(
        trajectory=trajectory, start_mode=v["start_mode"], start_time=v["start_time"],
        publish_rate_hz=v["publish_rate_hz"], sample_rate_hz=v["sample_rate_hz"],
        horizon=v["horizon"], frame_id=v["frame_id"], child_frame_id=v["child_frame_id"],
        path_duration=path_duration, path_sample_rate_hz=v["path.sample_rate_hz"])
