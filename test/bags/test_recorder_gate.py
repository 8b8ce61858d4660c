"""The recorder's gate: the odometry subscription made only once the typed topics are heard."""

import pytest

from vessel_control.core.errors import ParameterError

TOPICS = ["/gated/odom", "/gated/cmd_wrench:geometry_msgs/msg/WrenchStamped"]


def _recorder(ros, tmp_path, **parameters):
    from vessel_control.nodes.bag_recorder import BagRecorder
    return ros.start(BagRecorder, {"output": str(tmp_path / "bag"), "topics": TOPICS,
                                   "gate_topic": "/gated/odom", "discovery_period": 0.05,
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


def test_the_gate_opens_after_its_timeout_with_a_warning(ros, tmp_path, capfd):
    from nav_msgs.msg import Odometry

    ros.publisher(Odometry, "/gated/odom")
    _recorder(ros, tmp_path, gate_timeout=0.3)
    assert ros.spin_until(lambda: ros.probe.count_subscribers("/gated/odom") == 1, 5.0)
    assert "gate_timeout: subscribing to /gated/odom though /gated/cmd_wrench matched no " \
        "publisher yet" in capfd.readouterr().err


def test_a_gate_topic_that_is_not_recorded_is_refused(ros, tmp_path):
    with pytest.raises(ParameterError, match="gate_topic '/elsewhere' is not one of topics"):
        _recorder(ros, tmp_path, gate_topic="/elsewhere")
    assert not (tmp_path / "bag").exists()


@pytest.mark.parametrize("timeout", [-1.0, float("nan")])
def test_a_gate_timeout_below_zero_or_nan_is_refused(ros, tmp_path, timeout):
    with pytest.raises(ParameterError, match="gate_timeout must be >= 0"):
        _recorder(ros, tmp_path, gate_timeout=timeout)
    assert not (tmp_path / "bag").exists()
