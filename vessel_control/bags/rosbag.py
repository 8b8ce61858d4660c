"""
Bags in rosbag2 format, written and read with ``rosbags`` (no rclpy).

They are the recorder's storage (:class:`~vessel_control.bags.writer.BagWriter`, whose
names this module gives too); this module reads them and recovers a bag whose writer
was killed or whose disk refused it (:func:`recover_bag`).

A bag is a folder with ``metadata.yaml`` and one storage file, MCAP (``.mcap``,
Jazzy's default) or sqlite3 (``.db3``), in rosbag2 metadata version 9 so that
``ros2 bag info`` and ``ros2 bag play`` of a Jazzy install read it.
"""

from pathlib import Path
import shutil

from vessel_control.bags.salvage import salvaged_messages
from vessel_control.bags.writer import (BagWriter, qos_profile, RECORDING_INCOMPLETE_STATUS,
                                        STORAGES, typestore, WRITE_ERRORS)
from vessel_control.core.errors import ParameterError

__all__ = ["BagWriter", "RECORDING_INCOMPLETE_STATUS", "STORAGES", "WRITE_ERRORS", "bag_summary",
           "qos_profile", "read_bag", "recover_bag", "typestore"]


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
    if data_file.suffix not in (".mcap", ".db3"):
        raise ParameterError(f"{data_file} is neither .mcap nor .db3")
    messages = salvaged_messages(data_file)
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
