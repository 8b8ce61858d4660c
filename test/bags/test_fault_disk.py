"""
A full disk while recording: the bag stops, the count of what was lost is right, control goes on.

Three ways of filling a disk without root: a stand-in for the bag's file that refuses
(``ENOSPC``) every byte past a limit, a stand-in for ``shutil.disk_usage`` whose free space
shrinks, and, for the whole ``vessel_control run`` as a subprocess, the kernel's own refusal
of a file larger than ``RLIMIT_FSIZE`` (``EFBIG``, with ``SIGXFSZ`` ignored).
"""

import collections
import errno
import json
import os
from pathlib import Path
import resource
import signal
import subprocess
import sys

import numpy as np
import pytest
from test_bag import odometry_messages

from conftest import subprocess_env
from vessel_control.bags.rosbag import (BagWriter, read_bag, RECORDING_INCOMPLETE_STATUS,
                                        recover_bag)
from vessel_control.core.errors import ParameterError


class FullDisk:
    """A file object that takes ``limit`` bytes, then raises ENOSPC (writing what fits)."""

    def __init__(self, stream, limit):
        self._stream = stream
        self._room = limit
        self.refused = 0

    def write(self, data):
        data = bytes(data)
        if len(data) > self._room:
            self._stream.write(data[:self._room])
            self._room = 0
            self.refused += 1
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self._room -= len(data)
        return self._stream.write(data)

    def __getattr__(self, name):
        return getattr(self._stream, name)


def _fill_until_full(tmp_path, limit, count=4000, flush_period=1e-3):
    """Write ``count`` odometry messages to a bag whose file holds ``limit`` bytes."""
    writer = BagWriter(tmp_path / "bag", flush_period=flush_period).open()
    writer.add_topic("/odom", "nav_msgs/msg/Odometry")
    writer._writer.storage.bio = disk = FullDisk(writer._writer.storage.bio, limit)
    taken = [writer.write("/odom", k, data) for k, (_, data)
             in enumerate(odometry_messages(count))]
    writer.close()
    return writer, disk, taken


def test_a_full_disk_stops_the_bag_counts_what_was_lost_and_recover_reads_the_rest(tmp_path):
    writer, disk, taken = _fill_until_full(tmp_path, limit=300_000)
    status = writer.status()
    assert disk.refused == 1, "after the first refusal nothing more is written"
    assert not status["complete"] and status["needs_recovery"]
    assert status["written"] + status["lost"] == 4000
    assert 0 < status["written"] < 4000
    assert sum(taken) >= status["written"]      # taken, and then lost with their chunk
    assert status["report"].startswith(
        f"disk full after {status['written']} messages, {status['lost']} lost")
    assert f"vessel_control recover {tmp_path / 'bag'}" in status["report"]
    assert not (tmp_path / "bag" / "metadata.yaml").exists()
    recovered, counts = recover_bag(tmp_path / "bag", tmp_path / "fixed")
    # Exactly the messages counted as written, and in order: the lost ones are the tail.
    assert counts == {"/odom": status["written"]}
    stamps = [t for t, _ in read_bag(recovered)["/odom"]]
    assert stamps == list(range(status["written"]))
    print(f"file of 300,000 bytes: {status['written']} of 4000 messages written, "
          f"{status['lost']} lost, {status['written']} recovered")


def _first_chunk(tmp_path, messages):
    """
    Write ``messages`` to a bag with room and no timed flush; return where its first chunk is.

    Returns ``(start, end, count)``: the file offsets of the first chunk record (rosbags
    closes a chunk at 1 MiB) and the number of messages in it.
    """
    writer = BagWriter(tmp_path / "sizing", flush_period=1e9).open()
    writer.add_topic("/odom", "nav_msgs/msg/Odometry")
    storage = writer._writer.storage
    for k, data in enumerate(messages):
        chunk, start = storage.chunk, storage.bio.tell()
        writer.write("/odom", k, data)
        if storage.chunk is not chunk:
            end = storage.bio.tell()
            writer.close()
            path = storage.path
            with open(path, "rb") as stream:
                stream.seek(start)
                header = stream.read(9)
            assert header[0] == 0x06                    # a chunk record, then its index
            return start, start + 9 + int.from_bytes(header[1:], "little"), k + 1, end
    raise AssertionError("no chunk was closed")


@pytest.mark.parametrize("where", ["in its index", "in the chunk", "at its end"])
def test_a_chunk_written_whole_before_the_refusal_is_counted_as_written(tmp_path, where):
    """The count is what reached the file: exactly what ``recover`` finds there."""
    messages = [data for _, data in odometry_messages(4000)]
    start, end, in_chunk, index_end = _first_chunk(tmp_path, messages)
    assert end < index_end                 # the chunk's message index follows the chunk
    limit = {"in its index": end + 5, "in the chunk": (start + end) // 2,
             "at its end": end}[where]
    writer = BagWriter(tmp_path / "bag", flush_period=1e9).open()
    writer.add_topic("/odom", "nav_msgs/msg/Odometry")
    writer._writer.storage.bio = FullDisk(writer._writer.storage.bio, limit)
    taken = [writer.write("/odom", k, data) for k, data in enumerate(messages)]
    writer.close()
    status = writer.status()
    expected = 0 if where == "in the chunk" else in_chunk
    assert (status["written"], status["lost"]) == (expected, 4000 - expected), status
    assert status["written_is_exact"]
    assert writer.counts["/odom"] == expected
    assert sum(taken) >= expected           # taken into a chunk, and lost with it
    _, counts = recover_bag(tmp_path / "bag", tmp_path / "fixed")
    assert counts.get("/odom", 0) == status["written"]


def test_a_chunk_refused_in_its_index_during_a_flush_is_counted_as_written(tmp_path):
    messages = [data for _, data in odometry_messages(60)]
    sizing = BagWriter(tmp_path / "sizing", flush_period=1e9).open()
    sizing.add_topic("/odom", "nav_msgs/msg/Odometry")
    starts = []
    for k, data in enumerate(messages):
        sizing.write("/odom", k, data)
        starts.append(sizing._writer.storage.bio.tell())
        sizing.flush()                       # one chunk per message
    path = sizing._writer.storage.path
    sizing.close()
    with open(path, "rb") as stream:
        stream.seek(starts[40])
        header = stream.read(9)
    limit = starts[40] + 9 + int.from_bytes(header[1:], "little") + 3    # chunk 41's index
    writer = BagWriter(tmp_path / "bag", flush_period=1e9).open()
    writer.add_topic("/odom", "nav_msgs/msg/Odometry")
    writer._writer.storage.bio = FullDisk(writer._writer.storage.bio, limit)
    for k, data in enumerate(messages):
        writer.write("/odom", k, data)
        writer.flush()
    writer.close()
    status = writer.status()
    assert (status["written"], status["lost"]) == (41, 19), status
    _, counts = recover_bag(tmp_path / "bag", tmp_path / "fixed")
    assert counts == {"/odom": 41}


def test_a_count_that_cannot_be_checked_says_it_is_a_lower_bound(tmp_path, monkeypatch):
    import vessel_control.bags.writer as writer_module

    monkeypatch.setattr(writer_module, "mcap_record_complete", lambda path, start: None)
    writer, _, _ = _fill_until_full(tmp_path, limit=300_000)
    status = writer.status()
    assert not status["written_is_exact"] and status["written"] + status["lost"] == 4000
    assert status["report"].startswith(
        f"disk full after at least {status['written']} messages, at most {status['lost']} "
        f"lost")
    _, counts = recover_bag(tmp_path / "bag", tmp_path / "fixed")
    assert counts["/odom"] >= status["written"]


def test_a_disk_full_at_close_leaves_a_bag_that_recover_repairs(tmp_path):
    # Every message flushed to disk, then no room for the index written on close.
    writer2 = BagWriter(tmp_path / "bag2").open()
    writer2.add_topic("/odom", "nav_msgs/msg/Odometry")
    for k, (_, data) in enumerate(odometry_messages(300)):
        writer2.write("/odom", k, data)
    writer2.flush()
    size = writer2._writer.storage.bio.tell()
    writer2._writer.storage.bio = FullDisk(writer2._writer.storage.bio, 100)
    writer2.close()                                  # must not raise
    status = writer2.status()
    assert status["needs_recovery"] and status["written"] == 300 and status["lost"] == 0
    assert size > 0 and not (tmp_path / "bag2" / "metadata.yaml").exists()
    _, counts = recover_bag(tmp_path / "bag2", tmp_path / "fixed")
    assert counts == {"/odom": 300}


class ShrinkingDisk:
    """``shutil.disk_usage`` whose free space falls by ``step`` bytes a call."""

    def __init__(self, free, step):
        self.free, self.step, self.calls = free, step, 0

    def __call__(self, path):
        self.calls += 1
        usage = collections.namedtuple("usage", "total used free")(10**12, 0, self.free)
        self.free -= self.step
        return usage


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_below_the_minimum_free_space_the_bag_is_closed_cleanly_and_opens(tmp_path, storage):
    disk = ShrinkingDisk(free=200 * 2**20, step=10 * 2**20)
    writer = BagWriter(tmp_path / "bag", storage=storage, flush_period=1e-4,
                       min_free_bytes=100 * 2**20, disk_usage=disk).open()
    writer.add_topic("/odom", "nav_msgs/msg/Odometry")
    for k, (_, data) in enumerate(odometry_messages(2000)):
        writer.write("/odom", k, data)
    writer.set_custom_data("run", "kept after the stop")
    writer.close()
    status = writer.status()
    assert not status["complete"] and not status["needs_recovery"]
    assert status["written"] + status["lost"] == 2000 and status["written"] > 0
    assert "recording stopped cleanly" in status["report"]
    assert "below the minimum of 100 MiB" in status["report"]
    # The bag opens as it is, with every message counted as written and nothing else.
    stamps = [t for t, _ in read_bag(tmp_path / "bag")["/odom"]]
    assert stamps == list(range(status["written"]))
    text = (tmp_path / "bag" / "metadata.yaml").read_text()
    assert "kept after the stop" in text


def test_too_little_free_space_at_the_start_is_refused_naming_it(tmp_path):
    writer = BagWriter(tmp_path / "bag", min_free_bytes=2**40,
                       disk_usage=ShrinkingDisk(free=2**20, step=0))
    with pytest.raises(ParameterError, match="MiB free on the filesystem"):
        writer.open()
    assert not (tmp_path / "bag").exists()


def test_a_full_disk_during_a_run_leaves_control_untouched(tmp_path, monkeypatch):
    """The rows of a lockstep run whose bag fills up equal those of a run without a bag."""
    from vessel_control.runner.engine import run_scenario

    opened = BagWriter.open

    def open_on_a_small_disk(self):
        opened(self)
        self._writer.storage.bio = FullDisk(self._writer.storage.bio, 200_000)
        return self

    monkeypatch.setattr(BagWriter, "open", open_on_a_small_disk)
    full = run_scenario("ellipse", duration=3.0, bag=str(tmp_path / "bag"))
    free = run_scenario("ellipse", duration=3.0)
    recording = full.info["recording"]
    assert not recording["complete"] and recording["lost"] > 0, recording
    assert recording["report"].startswith("disk full after")
    np.testing.assert_array_equal(full.result.eta, free.result.eta)
    np.testing.assert_array_equal(full.result.tau, free.result.tau)
    assert full.info["health"]["problems"] == []


def _small_files(limit):
    """``preexec_fn``: files of this process may not grow beyond ``limit`` bytes (EFBIG)."""
    def apply():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return apply


def test_run_on_a_disk_that_refuses_prints_its_metrics_and_exits_4(tmp_path):
    """
    ``vessel_control run`` whose bag the kernel refuses past 3 MB: metrics, exit status 4.

    The kernel refuses any file of the process beyond 3 MB (``RLIMIT_FSIZE``), as a full
    3 MB filesystem would; metrics.json and the parameter file are small enough to write.
    """
    out = tmp_path / "run"
    done = subprocess.run(
        [sys.executable, "-m", "vessel_control.commands.cli", "run", "ellipse",
         "--duration", "20", "--out", str(out), "--no-figures"],
        capture_output=True, text=True, timeout=600, preexec_fn=_small_files(3_000_000),
        cwd=tmp_path)
    assert done.returncode == RECORDING_INCOMPLETE_STATUS, done.stdout + done.stderr
    assert "Traceback" not in done.stderr, done.stderr
    assert "settling" in done.stdout and "I(end)" in done.stdout       # the metrics
    metrics = json.loads((out / "metrics.json").read_text())
    recording = metrics["recording"]
    assert not recording["complete"] and recording["needs_recovery"]
    assert "File too large" in recording["stop_reason"]
    assert f"recording incomplete: the bag: {recording['report']}" in done.stderr
    assert metrics["health"]["problems"] == []
    _, counts = recover_bag(out / "bag", tmp_path / "fixed")
    assert recording["written_is_exact"]
    assert sum(counts.values()) == recording["written"]
    print(f"3 MB file limit, 20 s ellipse: {recording['written']} messages written, "
          f"{recording['lost']} lost, {sum(counts.values())} recovered; exit status "
          f"{done.returncode}")


def test_the_bag_recorder_exits_4_after_a_write_it_could_not_make(tmp_path):
    """The standalone recorder on a 100 kB file limit: an error naming what was lost, status 4."""
    env = dict(subprocess_env(), PYTHONUNBUFFERED="1")
    bag = tmp_path / "bag"
    recorder = subprocess.Popen(
        [sys.executable, "-m", "vessel_control.nodes.bag_recorder", "--ros-args",
         "-p", f"output:={bag}", "-p", "topics:=['/numbers:std_msgs/msg/String']",
         "-p", "flush_period:=0.05"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        preexec_fn=_small_files(100_000))
    publisher = subprocess.Popen(
        [sys.executable, str(Path(__file__).resolve().parents[1] / "_bag_publisher.py"),
         "1000", "5000"],
        env=env, stdout=subprocess.PIPE, text=True)
    try:
        assert publisher.wait(timeout=120) == 0
        recorder.send_signal(signal.SIGINT)
        output, _ = recorder.communicate(timeout=30)
    finally:
        for process in (recorder, publisher):
            if process.poll() is None:
                process.kill()
                process.wait()
    assert recorder.returncode == RECORDING_INCOMPLETE_STATUS, output
    assert "writing failed" in output and "lost" in output and "vessel_control recover" in output
    assert "Traceback" not in output, output
    _, counts = recover_bag(bag, tmp_path / "fixed")
    assert 0 < counts["/numbers"] < 5000


def test_the_bag_recorder_refuses_to_start_below_its_minimum_free_space(ros, tmp_path):
    from vessel_control.nodes.bag_recorder import BagRecorder

    with pytest.raises(ParameterError, match="MiB free on the filesystem"):
        ros.start(BagRecorder, {"output": str(tmp_path / "bag"),
                                "min_free_space_mb": float(2**40)})
    assert not (tmp_path / "bag").exists()
    with pytest.raises(ParameterError, match="min_free_space_mb must be >= 0"):
        ros.start(BagRecorder, {"output": str(tmp_path / "bag"), "min_free_space_mb": -1.0})


@pytest.mark.parametrize("limit", [14_961, 45_868, 50_853])
def test_each_message_taken_is_in_the_bag_when_a_flush_meets_the_full_disk(
        tmp_path, monkeypatch, limit):
    """
    A flush after every message, so that the disk fills during one: the counts agree.

    At these limits the chunk a flush closed reached the file whole and its index did
    not; its last message was then counted as written but reported as not taken.
    """
    import types

    import vessel_control.bags.writer as writer_module

    ticks = iter(range(10**9))
    monkeypatch.setattr(writer_module, "time", types.SimpleNamespace(
        monotonic=lambda: float(next(ticks))))
    writer, disk, taken = _fill_until_full(tmp_path, limit=limit, count=300,
                                           flush_period=0.5)
    status = writer.status()
    assert disk.refused == 1 and status["written_is_exact"]
    assert sum(taken) == status["written"] and status["written"] + status["lost"] == 300
    _, counts = recover_bag(tmp_path / "bag", tmp_path / "fixed")
    assert sum(counts.values()) == status["written"]
