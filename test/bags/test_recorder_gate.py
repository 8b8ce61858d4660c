"""The recorder's gate: the odometry subscription made only once the typed topics are heard."""

import pytest

from vessel_control.core.errors import ParameterError

TOPICS = ["/gated/odom", "/gated/cmd_wrench:geometry_msgs/msg/WrenchStamped"]


def _recorder(ros, tmp_path, **parameters):
    from vessel_control.nodes.bag_recorder import BagRecorder
    return ros.start(BagRecorder, {"output": str(tmp_path / "bag"), "topics": TOPICS,
                                   "gate_topics": ["/gated/odom"], "discovery_period": 0.05,
                                   **parameters})


def test_the_gate_topic_is_subscribed_once_the_typed_topics_have_publishers(ros, tmp_path):
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry

    ros.publisher(Odometry, "/gated/odom")
    recorder = _recorder(ros, tmp_path)
    ros.spin_for(0.5)
    # The odometry has a publisher and a known type, but no command publisher yet: closed.
    assert ros.probe.count_subscribers("/gated/odom") == 0
    assert "/gated/odom" not in recorder.received
    ros.publisher(WrenchStamped, "/gated/cmd_wrench")
    assert ros.spin_until(lambda: ros.probe.count_subscribers("/gated/odom") == 1, 5.0)
    assert "/gated/odom" in recorder.received


def test_several_gate_topics_open_together_once_every_typed_topic_has_a_publisher(
        ros, tmp_path):
    """A fleet's recorder: each vessel's odometry waits for every vessel's commands."""
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry

    fleet = ["/v1/odom", "/v2/odom", "/v1/cmd_wrench:geometry_msgs/msg/WrenchStamped",
             "/v2/cmd_wrench:geometry_msgs/msg/WrenchStamped"]
    for odom in ("/v1/odom", "/v2/odom"):
        ros.publisher(Odometry, odom)
    _recorder(ros, tmp_path, topics=fleet, gate_topics=["/v1/odom", "/v2/odom"])
    ros.publisher(WrenchStamped, "/v1/cmd_wrench")
    ros.spin_for(0.5)
    # One vessel's commands heard, not the other's: both odometry topics stay closed.
    assert [ros.probe.count_subscribers(t) for t in ("/v1/odom", "/v2/odom")] == [0, 0]
    ros.publisher(WrenchStamped, "/v2/cmd_wrench")
    assert ros.spin_until(lambda: [ros.probe.count_subscribers(t)
                                   for t in ("/v1/odom", "/v2/odom")] == [1, 1], 5.0)


def test_the_gate_opens_after_its_timeout_with_a_warning(ros, tmp_path, capfd):
    from nav_msgs.msg import Odometry

    ros.publisher(Odometry, "/gated/odom")
    _recorder(ros, tmp_path, gate_timeout=0.3)
    assert ros.spin_until(lambda: ros.probe.count_subscribers("/gated/odom") == 1, 5.0)
    assert "gate_timeout: subscribing to /gated/odom though /gated/cmd_wrench matched no " \
        "publisher yet" in capfd.readouterr().err


def test_a_gate_topic_that_is_not_recorded_is_refused(ros, tmp_path):
    with pytest.raises(ParameterError, match="gate_topics: '/elsewhere' is not one of topics"):
        _recorder(ros, tmp_path, gate_topics=["/gated/odom", "/elsewhere"])
    assert not (tmp_path / "bag").exists()


@pytest.mark.parametrize("timeout", [-1.0, float("nan")])
def test_a_gate_timeout_below_zero_or_nan_is_refused(ros, tmp_path, timeout):
    with pytest.raises(ParameterError, match="gate_timeout must be >= 0"):
        _recorder(ros, tmp_path, gate_timeout=timeout)
    assert not (tmp_path / "bag").exists()
