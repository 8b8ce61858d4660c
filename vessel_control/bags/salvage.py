"""
What a bag's storage file holds after its writer was killed or its disk refused it.

No rclpy. :func:`salvaged_messages` reads every message a footer-less MCAP file or an
sqlite3 file still holds (what ``vessel_control recover`` copies into a new bag);
:func:`mcap_record_complete` tells whether one MCAP record reached the file whole, so
that a writer stopped by a refused write counts exactly the messages a recovery finds.
"""

import sqlite3

__all__ = ["MCAP_CHUNK", "mcap_record_complete", "salvaged_messages"]

#: The opcode of an MCAP chunk record (its messages follow, in one record).
MCAP_CHUNK = 0x06
#: An MCAP record's header: opcode (1 byte) and content length (8 bytes, little-endian).
_HEADER = 9


def mcap_record_complete(path, start, opcode=MCAP_CHUNK):
    """
    Return whether the MCAP record written from byte ``start`` of ``path`` is there whole.

    Parameters
    ----------
    path : str or Path
        The MCAP file, closed by its writer (what it holds is what reached the disk).
    start : int
        The offset at which the writer began the record.
    opcode : int
        The record's opcode (a chunk's, by default).

    Returns
    -------
    bool or None
        True when the file holds the record's header and all its content, False when it
        holds less, None when the file cannot be read (nothing can be said).

    """
    try:
        with open(path, "rb") as stream:
            size = stream.seek(0, 2)
            stream.seek(start)
            header = stream.read(_HEADER)
    except OSError:
        return None
    if len(header) < _HEADER or header[0] != opcode:
        return False
    return size >= start + _HEADER + int.from_bytes(header[1:], "little")


def _mcap_messages(path):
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


def _sqlite_messages(path):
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


def salvaged_messages(path):
    """
    Yield ``(topic, msgtype, msgdef, log_time_ns, data)`` of a bag's storage file, in order.

    ``path`` is an ``.mcap`` file (with or without its footer: a truncated last record
    ends the messages) or a ``.db3`` one (its committed rows; ``msgdef`` is None).
    """
    suffix = str(path).rsplit(".", 1)[-1]
    if suffix == "mcap":
        return _mcap_messages(path)
    if suffix == "db3":
        return _sqlite_messages(path)
    raise ValueError(f"{path} is neither .mcap nor .db3")
