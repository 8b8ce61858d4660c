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

A full disk. A write or flush that fails (``ENOSPC`` and any other ``OSError``, an
sqlite3 "disk is full") never raises out of :meth:`BagWriter.write`: the writer stops
writing, keeps the reason in ``stop_reason``, counts every message it could not put on
disk in ``lost`` (the chunk that failed included) and leaves a bag that ``recover``
repairs (``needs_recovery``). With ``min_free_bytes`` it looks at the free space of the
bag's filesystem (``shutil.disk_usage``) at open and at every flush, and stops *cleanly*
before the disk is full: the bag is closed with its index and ``metadata.yaml``, and
opens as it is.
"""

import errno
import os
from pathlib import Path
import shutil
import sqlite3
import time

from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                                QosTime)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores
import yaml

from vessel_control.core.errors import ParameterError

__all__ = ["BagWriter", "RECORDING_INCOMPLETE_STATUS", "STORAGES", "WRITE_ERRORS", "bag_summary",
           "qos_profile", "read_bag", "recover_bag", "typestore"]

STORAGES = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
_TYPESTORE = None
_ZERO = QosTime(0, 0)
_INFINITE = QosTime(9223372036, 854775807)
#: What a write to a full (or failing) disk raises: the OS's errors and sqlite3's.
WRITE_ERRORS = (OSError, sqlite3.Error)
_MIB = 1024 * 1024
#: The exit status of a program whose recording is incomplete (messages not written).
RECORDING_INCOMPLETE_STATUS = 4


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
    min_free_bytes : int
        Stop recording cleanly when the bag's filesystem has less free space than this
        (looked at on open and at every flush; 0: never). It must exceed what one
        ``flush_period`` writes, plus the index written on close.
    disk_usage : callable
        ``shutil.disk_usage`` (or a stand-in with the same result's ``free``).

    Use :meth:`open` and :meth:`close` in ``try/finally``: rosbags' context manager
    discards the bag on any exception, Ctrl-C included.

    """

    def __init__(self, path, storage="mcap", flush_period=0.5, min_free_bytes=0,
                 disk_usage=shutil.disk_usage):
        if storage not in STORAGES:
            raise ParameterError(f"storage must be one of {sorted(STORAGES)}, got {storage!r}")
        if not flush_period > 0.0:
            raise ParameterError(f"flush_period must be > 0, got {flush_period}")
        if not min_free_bytes >= 0:
            raise ParameterError(f"min_free_bytes must be >= 0, got {min_free_bytes}")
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
        self.min_free_bytes = int(min_free_bytes)
        self._disk_usage = disk_usage
        #: Messages on disk (flushed), and messages that never got there.
        self.written = self.lost = 0
        self._committed = 0            # messages surely on disk (flushed)
        #: Why recording stopped before :meth:`close`, or None while it goes on.
        self.stop_reason = None
        #: True when the bag was left without its index or ``metadata.yaml``: ``recover``.
        self.needs_recovery = False
        self._custom_data = {}

    def open(self):  # noqa: A003 (the public name, as rosbags' Writer.open)
        """
        Create the bag folder and its storage file.

        Raises ``ParameterError`` when the filesystem has less than ``min_free_bytes``
        free already (nothing is created).
        """
        if self.min_free_bytes:
            existing = self.path.absolute().parent
            while not existing.exists() and existing != existing.parent:
                existing = existing.parent      # the folders the bag's path will create
            free = self._disk_usage(existing).free
            if free < self.min_free_bytes:
                raise ParameterError(
                    f"only {free / _MIB:.1f} MiB free on the filesystem of {self.path}, less "
                    f"than the {self.min_free_bytes / _MIB:g} MiB the minimum free space asks; "
                    f"nothing recorded")
        self._writer.open()
        self.is_open = True
        return self

    @property
    def recording(self):
        """Return whether messages are still being written (open and not stopped)."""
        return self.is_open and self.stop_reason is None

    def status(self):
        """
        Return what the bag holds, as a dict (the ``recording`` section of a run).

        ``complete`` (no message lost), ``written`` (messages in the bag),
        ``lost`` (messages that never reached it), ``stop_reason`` (None or a sentence),
        ``needs_recovery`` (the bag has no index: ``vessel_control recover``) and
        ``report`` (:meth:`report`).
        """
        return {"complete": self.stop_reason is None and not self.lost,
                "written": self.written, "lost": self.lost, "stop_reason": self.stop_reason,
                "needs_recovery": self.needs_recovery, "report": self.report()}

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
        """
        Store ``key: value`` (strings) in ``custom_data`` of ``metadata.yaml``.

        After a clean stop (the bag closed already) the ``metadata.yaml`` written then is
        updated; a bag that needs recovery has none to update.
        """
        key, value = str(key), str(value)
        self._custom_data[key] = value
        if self.is_open:
            self._writer.set_custom_data(key, value)
            return
        metadata = self.path / "metadata.yaml"
        if metadata.exists():
            try:
                with open(metadata, encoding="utf-8") as stream:
                    document = yaml.safe_load(stream)
                info = document["rosbag2_bagfile_information"]
                info["custom_data"] = dict(info.get("custom_data") or {}, **self._custom_data)
                temporary = metadata.with_suffix(".yaml.tmp")
                with open(temporary, "w", encoding="utf-8") as stream:
                    yaml.safe_dump(document, stream, default_flow_style=False)
                temporary.replace(metadata)
            except WRITE_ERRORS:
                pass       # the bag opens without it; analysis then asks for its settings

    def write(self, topic, timestamp_ns, data):
        """
        Append one serialized message received at ``timestamp_ns`` (int ns).

        Returns whether it was taken; once recording has stopped (a failed write, the
        minimum free space reached, the bag closed) every message is counted in ``lost``.
        It never raises for the disk.
        """
        if not self.recording:
            self.lost += 1
            return False
        self.written += 1
        try:
            self._writer.write(self._connections[topic], int(timestamp_ns), data)
        except WRITE_ERRORS as exc:
            self._fail(exc)
            return False
        self.counts[topic] += 1
        self._pending += 1
        if time.monotonic() - self._last_flush >= self.flush_period:
            self.flush()
        return self.recording

    def flush(self):
        """
        Put everything written so far on disk (see the module docstring).

        Then look at the free space; below ``min_free_bytes``, stop cleanly.
        """
        storage = self._writer.storage
        if not self.recording or storage is None:
            return
        if self._pending:
            try:
                # rosbags exposes no flush: close the pending MCAP chunk / commit sqlite3 rows.
                if self.storage == "mcap":
                    storage.close_chunk()
                    storage.bio.flush()
                    os.fsync(storage.bio.fileno())
                else:
                    storage.conn.commit()
            except WRITE_ERRORS as exc:
                self._fail(exc)
                return
            self._committed = self.written
        self._pending = 0
        self._last_flush = time.monotonic()
        if self.min_free_bytes:
            try:
                free = self._disk_usage(self.path).free
            except OSError:
                return
            if free < self.min_free_bytes:
                self._stop_cleanly(free)

    def _unwritten(self):
        """Messages taken but not on disk: MCAP's pending chunk, sqlite3's uncommitted rows."""
        storage = self._writer.storage
        if self.storage == "mcap" and storage is not None and hasattr(storage, "chunk"):
            # rosbags closes a chunk by itself at 1 MiB: what is in the open one is all
            # that a failed write loses.
            return sum(len(rows) for rows in storage.chunk.msgs.values())
        return self.written - self._committed

    def _fail(self, exc):
        """Stop after a failed write; count what never reached the disk; leave it to recover."""
        full = (isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT)) or \
            "full" in str(exc)
        unwritten = min(self._unwritten(), self.written)
        self.written -= unwritten
        self.lost += unwritten
        self._pending = 0
        self.stop_reason = "disk full" if full else f"writing failed ({exc})"
        self.needs_recovery = True
        self.is_open = False
        try:
            self._writer.abort()         # close the file; no index, no metadata
        except WRITE_ERRORS:
            pass

    def _stop_cleanly(self, free):
        """Close the bag now, while it can be: less than ``min_free_bytes`` is free."""
        self.close()
        if self.stop_reason is None:       # close() itself did not fail
            self.stop_reason = (f"free space fell to {free / _MIB:.1f} MiB, below the minimum "
                                f"of {self.min_free_bytes / _MIB:g} MiB")

    def report(self):
        """
        Return one sentence on what was recorded and lost, and what to do about it.

        ``"disk full after 13453 messages, 1040 lost: ..."``; for a bag with nothing lost,
        ``"N messages recorded, 0 lost"``.
        """
        if self.stop_reason is None:
            return f"{self.written} messages recorded, {self.lost} lost"
        text = f"{self.stop_reason} after {self.written} messages, {self.lost} lost"
        if self.needs_recovery:
            return (f"{text}: recording stopped; the bag has no index, "
                    f"'vessel_control recover {self.path} --out DIR' (DIR on a disk with room) "
                    f"makes it readable")
        return f"{text}: recording stopped cleanly; the bag is closed and opens as it is"

    def close(self):
        """
        Write the index and ``metadata.yaml``; safe to call twice.

        It never raises for the disk: a close that fails is reported as a failed
        :meth:`write` is (``stop_reason``, ``needs_recovery``).
        """
        if self.is_open:
            try:
                self._writer.close()
            except WRITE_ERRORS as exc:
                self._fail(exc)
                return
            self.is_open = False
            self._committed = self.written
            self._pending = 0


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
