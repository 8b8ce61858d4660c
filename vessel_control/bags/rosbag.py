"""
Bags in rosbag2 format, written and read with ``rosbags`` (no rclpy).

They are the recorder's storage; this module also recovers a bag whose writer was
killed.

A bag is a folder with ``metadata.yaml`` and one storage file, MCAP (``.mcap``,
Jazzy's default) or sqlite3 (``.db3``), in rosbag2 metadata version 9 so that
``ros2 bag info`` and ``ros2 bag play`` of a Jazzy install read it.

Crash safety. rosbags keeps an MCAP chunk in memory until it reaches 1 MiB and
commits sqlite3 rows only in ``close()``, so a killed writer loses everything
not yet flushed. :class:`BagWriter` flushes at least every ``flush_period``
seconds of wall time (an MCAP chunk closed and written, or an sqlite3 commit), so
a SIGKILL loses at most that much. Such a bag has no ``metadata.yaml`` (and an
MCAP file no footer); :func:`recover_bag` rebuilds a readable bag from it.
"""

import os
from pathlib import Path
import shutil
import sqlite3
import time

from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                                QosTime)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores

from vessel_control.core.errors import ParameterError

__all__ = ["BagWriter", "STORAGES", "bag_summary", "qos_profile", "read_bag", "recover_bag",
           "typestore"]

STORAGES = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
_TYPESTORE = None
_ZERO = QosTime(0, 0)
_INFINITE = QosTime(9223372036, 854775807)


def typestore():
    """Return the ROS 2 Jazzy type store, message definitions and CDR codecs (cached)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def qos_profile(reliable=True, transient_local=False, depth=10):
    """
    Return a rosbags QoS description for a topic's ``offered_qos_profiles``.

    ``ros2 bag play`` replays each topic with the QoS recorded here.
    """
    return Qos(QosHistory.KEEP_LAST, depth,
               QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
               QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
               _INFINITE, _INFINITE, QosLiveliness.AUTOMATIC, _INFINITE, False)


class BagWriter:
    """
    Write serialized (CDR) ROS 2 messages to a rosbag2 bag, crash-tolerantly.

    Parameters
    ----------
    path : str or Path
        The bag folder to create; it must not exist.
    storage : {"mcap", "sqlite3"}
    flush_period : float
        Wall-clock seconds between flushes to disk (bounds the loss on SIGKILL).

    Use :meth:`open` and :meth:`close` in ``try/finally``: rosbags' context manager
    discards the bag on any exception, Ctrl-C included.

    """

    def __init__(self, path, storage="mcap", flush_period=0.5):
        if storage not in STORAGES:
            raise ParameterError(f"storage must be one of {sorted(STORAGES)}, got {storage!r}")
        if not flush_period > 0.0:
            raise ParameterError(f"flush_period must be > 0, got {flush_period}")
        self.path = Path(path)
        if self.path.exists():
            raise ParameterError(f"bag path {self.path} exists already; choose a new folder")
        self.storage = storage
        self.flush_period = float(flush_period)
        self._writer = Writer(self.path, version=9, storage_plugin=STORAGES[storage])
        self._connections = {}
        self._pending = 0
        self._last_flush = time.monotonic()
        self.counts = {}
        self.is_open = False

    def open(self):  # noqa: A003 (the public name, as rosbags' Writer.open)
        """Create the bag folder and its storage file."""
        self._writer.open()
        self.is_open = True
        return self

    def add_topic(self, topic, msgtype, qos=None):
        """Register ``topic`` with type ``msgtype`` (``pkg/msg/Name``); returns nothing."""
        if topic in self._connections:
            return
        profiles = () if qos is None else (qos,)
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=typestore(), offered_qos_profiles=profiles)
        self.counts[topic] = 0

    def has_topic(self, topic):
        """Whether ``topic`` is registered."""
        return topic in self._connections

    def set_custom_data(self, key, value):
        """Store ``key: value`` (strings) in ``custom_data`` of ``metadata.yaml``."""
        self._writer.set_custom_data(str(key), str(value))

    def write(self, topic, timestamp_ns, data):
        """Append one serialized message received at ``timestamp_ns`` (int ns)."""
        self._writer.write(self._connections[topic], int(timestamp_ns), data)
        self.counts[topic] += 1
        self._pending += 1
        if time.monotonic() - self._last_flush >= self.flush_period:
            self.flush()

    def flush(self):
        """Put everything written so far on disk (see the module docstring)."""
        storage = self._writer.storage
        if storage is not None and self._pending:
            # rosbags exposes no flush: close the pending MCAP chunk / commit sqlite3 rows.
            if self.storage == "mcap":
                storage.close_chunk()
                storage.bio.flush()
                os.fsync(storage.bio.fileno())
            else:
                storage.conn.commit()
        self._pending = 0
        self._last_flush = time.monotonic()

    def close(self):
        """Write the index and ``metadata.yaml``; safe to call twice."""
        if self.is_open:
            self.is_open = False
            self._writer.close()


def _recovered_messages_mcap(path):
    """(topic, msgtype, msgdef, log_time, data) of a footer-less MCAP file, in file order."""
    from mcap.reader import NonSeekingReader

    with open(path, "rb") as stream:
        reader = NonSeekingReader(stream, validate_crcs=False)
        try:
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                yield (channel.topic, schema.name, schema.data.decode(), message.log_time,
                       message.data)
        except Exception:  # noqa: BLE001 - a truncated last record ends the usable data
            return


def _recovered_messages_sqlite(path):
    connection = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        topics = {row[0]: (row[1], row[2]) for row in
                  connection.execute("SELECT id, name, type FROM topics")}
        for topic_id, timestamp, data in connection.execute(
                "SELECT topic_id, timestamp, data FROM messages ORDER BY id"):
            name, msgtype = topics[topic_id]
            yield name, msgtype, None, timestamp, data
    finally:
        connection.close()


def recover_bag(source, destination=None, storage="mcap"):
    """
    Rebuild a readable bag from one whose writer was killed.

    Parameters
    ----------
    source : str or Path
        The damaged bag folder (or its ``.mcap`` / ``.db3`` file).
    destination : str or Path, optional
        The new bag folder; default ``<source>_recovered``.
    storage : {"mcap", "sqlite3"}
        Storage of the new bag.

    Returns
    -------
    (Path, dict)
        The new bag and the count of messages recovered per topic.

    """
    source = Path(source)
    if not source.exists():
        raise FileNotFoundError(f"no bag at {source}")
    if source.is_dir():
        files = sorted(list(source.glob("*.mcap")) + list(source.glob("*.db3")))
        if not files:
            raise ParameterError(f"{source} holds no .mcap or .db3 file")
        data_file = files[0]
        folder = source
    else:
        data_file, folder = source, source.parent
    destination = (Path(destination) if destination
                   else folder.with_name(folder.name + "_recovered"))
    if data_file.suffix == ".mcap":
        messages = _recovered_messages_mcap(data_file)
    elif data_file.suffix == ".db3":
        messages = _recovered_messages_sqlite(data_file)
    else:
        raise ParameterError(f"{data_file} is neither .mcap nor .db3")
    writer = BagWriter(destination, storage=storage, flush_period=5.0)
    writer.open()
    try:
        known = set(typestore().types)
        for topic, msgtype, _, timestamp, data in messages:
            if not writer.has_topic(topic):
                if msgtype not in known:
                    raise ParameterError(f"topic {topic}: type {msgtype} is not a Jazzy type")
                writer.add_topic(topic, msgtype)
            writer.write(topic, timestamp, data)
    except BaseException:
        writer.close()
        shutil.rmtree(destination, ignore_errors=True)
        raise
    writer.close()
    return destination, dict(writer.counts)


def read_bag(path, topics=None):
    """
    All messages of a bag, decoded: ``{topic: [(timestamp_ns, message), ...]}``.

    ``topics`` limits the topics read. Types are decoded with the Jazzy type store.
    """
    from rosbags.highlevel import AnyReader

    path = Path(path)
    if not (path / "metadata.yaml").exists():
        raise FileNotFoundError(
            f"{path} is not a readable bag (no metadata.yaml); if its recording was killed, "
            f"run: vessel_control recover {path}")
    out = {}
    with AnyReader([path], default_typestore=typestore()) as reader:
        connections = [c for c in reader.connections if topics is None or c.topic in topics]
        for connection, timestamp, raw in reader.messages(connections=connections):
            out.setdefault(connection.topic, []).append(
                (timestamp, reader.deserialize(raw, connection.msgtype)))
    return out


def bag_summary(path):
    """``{topic: (msgtype, count)}`` from a bag's metadata."""
    from rosbags.highlevel import AnyReader

    with AnyReader([Path(path)], default_typestore=typestore()) as reader:
        return {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
