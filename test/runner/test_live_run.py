"""run --live: the live view beside the loop changes nothing the run computes, and serves it."""

import pytest

from benchmarks.live import FoxgloveClient, free_port
from vessel_control.commands.cli import main
from vessel_control.runner.engine import run_scenario

pytest.importorskip("foxglove", reason="the live extra: pip install 'vessel_control[live]'")
pytest.importorskip("websockets", reason="the test extra's websockets")


def test_a_lockstep_run_watched_live_computes_the_same_and_a_client_sees_it():
    plain = run_scenario("ellipse", duration=10.0)
    port = free_port()
    client = FoxgloveClient(port, seconds=120.0)
    # Beside a second suite the client's own start-up outlasted a 3 s run: it connected
    # after the run's server had gone. It is ready (trying to connect) before the run.
    assert client.wait_ready(), "the client process did not start"
    watched = run_scenario("ellipse", duration=10.0, live=port)
    received = client.close()
    # Deterministic: the same steps to the last bit, with or without the view.
    assert watched.metrics["I"] == plain.metrics["I"]
    assert watched.metrics["rms"] == plain.metrics["rms"]
    live = watched.info["live"]
    assert live["port"] == port and not client.errors
    assert {"/odom", "/markers", "/cmd_wrench"} <= set(client.channels.values())
    assert received > 0 and live["bridge_messages"] > 0


def test_run_live_refuses_a_port_in_use_naming_it(tmp_path, capsys):
    import socket

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        status = main(["run", "ellipse", "--duration", "1", "--live", "--port", str(port),
                       "--no-bag", "--no-figures", "--out", str(tmp_path / "run")])
    assert status == 1
    assert f"port {port} on 127.0.0.1: the server could not start" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()                   # a failed run leaves nothing


def test_run_refuses_a_port_out_of_range(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["run", "ellipse", "--live", "--port", "70000"])
    assert stop.value.code == 2
    assert "the port must be an integer in [0, 65535], got '70000'" in capsys.readouterr().err
