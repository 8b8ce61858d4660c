"""
The bag writer: rosbag2 bags (MCAP or sqlite3) written with ``rosbags``, crash-tolerantly.

No rclpy. Crash safety. rosbags keeps an MCAP chunk in memory until it reaches 1 MiB and
commits sqlite3 rows only in ``close()``, so a killed writer loses everything
not yet flushed. :class:`BagWriter` flushes at least every ``flush_period``
seconds of wall time (an MCAP chunk closed and written, or an sqlite3 commit), so
a SIGKILL loses at most that much. Such a bag has no ``metadata.yaml`` (and an
MCAP file no footer); :func:`~vessel_control.bags.rosbag.recover_bag` rebuilds a
readable bag from it.

A full disk. A write or flush that fails (``ENOSPC`` and any other ``OSError``, an
sqlite3 "disk is full") never raises out of :meth:`BagWriter.write`: the writer stops
writing, keeps the reason in ``stop_reason``, counts every message it could not put on
disk in ``lost`` and leaves a bag that ``recover`` repairs (``needs_recovery``). The
count is what reached the file: an MCAP chunk whose record was written whole before
the refusal (it came in the chunk's index, after it) is counted as written, as
``recover`` finds it; where the file cannot be read back to tell, the chunk is counted
as lost and ``written_is_exact`` is false (``written`` is then a lower bound).

With ``min_free_bytes`` it looks at the free space of the bag's filesystem
(``shutil.disk_usage``) at open and at every flush, and stops *cleanly* before the disk
is full: the bag is closed with its index and ``metadata.yaml``, and opens as it is.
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

from vessel_control.bags.salvage import mcap_record_complete
from vessel_control.core.errors import ParameterError

__all__ = ["BagWriter", "RECORDING_INCOMPLETE_STATUS", "STORAGES", "WRITE_ERRORS", "qos_profile",
           "typestore"]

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
        #: False when a refused write left it unknown whether a chunk reached the file:
        #: ``written`` is then a lower bound (and ``lost`` an upper one).
        self.written_is_exact = True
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

        ``complete`` (no message lost), ``written`` (messages in the bag: what
        ``vessel_control recover`` finds in it), ``written_is_exact`` (false: ``written``
        is a lower bound, see the module docstring), ``lost`` (messages that never
        reached it), ``stop_reason`` (None or a sentence), ``needs_recovery`` (the bag has
        no index: ``vessel_control recover``) and ``report`` (:meth:`report`).
        """
        return {"complete": self.stop_reason is None and not self.lost,
                "written": self.written, "written_is_exact": self.written_is_exact,
                "lost": self.lost, "stop_reason": self.stop_reason,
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

        Returns whether it was taken: it is in the bag, or pending for the next flush.
        Once recording has stopped (a failed write, the minimum free space reached, the
        bag closed) every message is counted in ``lost`` and refused. It never raises for
        the disk.
        """
        if not self.recording:
            self.lost += 1
            return False
        self.written += 1
        self.counts[topic] += 1
        start = self._file_position()
        try:
            self._writer.write(self._connections[topic], int(timestamp_ns), data)
        except WRITE_ERRORS as exc:
            # Only closing the chunk (at 1 MiB) writes to the file; the chunk holds this one.
            lost = self.lost
            self._fail(exc, start)
            return self.lost == lost        # its chunk reached the file whole, or not
        self._pending += 1
        if time.monotonic() - self._last_flush >= self.flush_period:
            # The flush may fail or stop the bag; this message is taken unless its chunk
            # was counted lost (a chunk whose record reached the file whole is kept).
            lost = self.lost
            self.flush()
            return self.lost == lost
        return True

    def flush(self):
        """
        Put everything written so far on disk (see the module docstring).

        Then look at the free space; below ``min_free_bytes``, stop cleanly.
        """
        storage = self._writer.storage
        if not self.recording or storage is None:
            return
        if self._pending:
            start, closing = self._file_position(), self._in_chunk()
            try:
                # rosbags exposes no flush: close the pending MCAP chunk / commit sqlite3 rows.
                if self.storage == "mcap":
                    storage.close_chunk()
                    storage.bio.flush()
                    os.fsync(storage.bio.fileno())
                else:
                    storage.conn.commit()
            except WRITE_ERRORS as exc:
                self._fail(exc, start, closing)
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

    def _mcap(self):
        """Return rosbags' MCAP storage while it is open, else None."""
        storage = self._writer.storage
        if self.storage == "mcap" and storage is not None and hasattr(storage, "chunk"):
            return storage
        return None

    def _file_position(self):
        """Return where the MCAP file's next record begins (None for sqlite3)."""
        storage = self._mcap()
        return None if storage is None else storage.bio.tell()

    def _in_chunk(self):
        """Return the messages in MCAP's pending chunk by topic (None for sqlite3)."""
        storage = self._mcap()
        if storage is None:
            return None
        topics = {connection.id: topic for topic, connection in self._connections.items()}
        return {topics[cid]: len(rows) for cid, rows in storage.chunk.msgs.items() if rows}

    def _fail(self, exc, start=None, closing=None):
        """
        Stop after a failed write; count what never reached the disk; leave it to recover.

        ``start`` is where the MCAP file's next record began before the failed operation
        and ``closing`` the messages of the chunk it closed, when it was known before (a
        flush); otherwise the chunk still pending is the one whose closing failed (rosbags
        empties it last). sqlite3 loses the rows not committed.
        """
        full = (isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT)) or \
            "full" in str(exc)
        storage = self._mcap()
        by_topic = {}
        if storage is not None:
            pending = self._in_chunk()
            by_topic = pending if pending or closing is None else closing
            chunk, path = sum(by_topic.values()), storage.path
        else:
            chunk, path = self.written - self._committed, None
        self._pending = 0
        self.stop_reason = "disk full" if full else f"writing failed ({exc})"
        self.needs_recovery = True
        self.is_open = False
        try:
            self._writer.abort()         # close the file; no index, no metadata
        except WRITE_ERRORS:
            pass
        if chunk and path is not None and start is not None:
            whole = mcap_record_complete(path, start)   # what the file holds, now closed
            if whole is None:
                self.written_is_exact = False
            elif whole:
                chunk = 0
        if chunk:
            for topic, count in by_topic.items():
                self.counts[topic] -= count
        unwritten = min(chunk, self.written)
        self.written -= unwritten
        self.lost += unwritten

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
        ``"N messages recorded, 0 lost"``; ``"at least 13453 ... at most 1040 lost"``
        where the count is a lower bound (``written_is_exact``).
        """
        if self.stop_reason is None:
            return f"{self.written} messages recorded, {self.lost} lost"
        if self.written_is_exact:
            text = f"{self.stop_reason} after {self.written} messages, {self.lost} lost"
        else:
            text = (f"{self.stop_reason} after at least {self.written} messages, at most "
                    f"{self.lost} lost")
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
            start, closing = self._file_position(), self._in_chunk()
            try:
                self._writer.close()
            except WRITE_ERRORS as exc:
                self._fail(exc, start, closing)
                return
            self.is_open = False
            self._committed = self.written
            self._pending = 0
