"""Recover a truncated MCAP bag (a recording killed before it finished): keep its intact records, drop a torn
tail, and write a complete, indexed file (summary, chunk index, statistics) that any MCAP reader opens.

The records are read in file order with mcap's stream reader, checking each chunk's CRC; reading stops at the
first record that is cut short or corrupt. Schemas, channels, messages, attachments and metadata before that
point are written again, unchanged, with ``mcap``'s writer; the output goes to a temporary file beside it and
is moved in place only when complete.
"""

from __future__ import annotations

import os
import struct
import tempfile
from dataclasses import dataclass
from pathlib import Path

from mrsched.errors import InputError

MAGIC = b"\x89MCAP0\r\n"


@dataclass(frozen=True)
class Recovered:
    """What :func:`recover_bag` kept: messages, channels, the intact bytes and the torn tail it ignored."""

    out: Path
    messages: int
    channels: int
    intact_bytes: int
    torn_bytes: int


def default_out(path: Path) -> Path:
    """Where a recovered bag goes by default: the bag a ``X.mcap.<random>.part`` file was being recorded as
    (``X.mcap``), else ``<name>.recovered.mcap`` beside it."""
    name = path.name
    if name.endswith(".part") and ".mcap." in name:
        return path.with_name(name[: name.rindex(".mcap.") + len(".mcap")])
    stem = name[:-len(".mcap")] if name.endswith(".mcap") else name
    return path.with_name(f"{stem}.recovered.mcap")


def recover_bag(path: Path | str, out: Path | str) -> Recovered:
    """Write the intact records of the MCAP file ``path`` to ``out`` as a complete, indexed file.

    Raises :class:`InputError` (one line) when ``path`` is not an MCAP file or ``out`` cannot be written.
    """
    import zstandard
    from mcap.exceptions import McapError
    from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader
    from mcap.writer import Writer

    path, out = Path(path), Path(out)
    if not path.is_file():
        raise InputError("no such file", where=str(path))
    if out.resolve() == path.resolve():
        raise InputError("is the file being recovered; choose another --out", where=f"--out {out}")
    parent = out.parent if str(out.parent) else Path(".")
    if out.is_dir() or not parent.is_dir() or not os.access(parent, os.W_OK):
        raise InputError("cannot be written (a directory, or its directory is missing or read-only)",
                         where=f"--out {out}")
    size = path.stat().st_size
    with path.open("rb") as f:
        if f.read(len(MAGIC)) != MAGIC:
            raise InputError("not an MCAP file (it does not start with the MCAP magic bytes)", where=str(path))
        f.seek(0)
        reader = StreamReader(f, validate_crcs=True, record_size_limit=size)
        fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".part", dir=parent)
        try:
            with os.fdopen(fd, "wb") as dst:
                writer: Writer | None = None
                schema_ids: dict[int, int] = {}
                channel_ids: dict[int, int] = {}
                messages = 0
                intact = len(MAGIC)
                records = reader.records
                while True:
                    try:
                        record = next(records)
                    except StopIteration:  # a clean end: the footer and the closing magic were read
                        intact = f.tell()
                        break
                    except (McapError, EOFError, ValueError, OSError, RuntimeError, struct.error,
                            zstandard.ZstdError):  # lz4 raises RuntimeError on bad data
                        break  # a torn tail or a corrupt record: what follows is not trusted
                    if isinstance(record, Header):
                        writer = Writer(dst)
                        writer.start(profile=record.profile, library=record.library)
                    elif writer is None:
                        raise InputError("not an MCAP file (no header record after the magic bytes)",
                                         where=str(path))
                    elif isinstance(record, Schema) and record.id not in schema_ids:
                        schema_ids[record.id] = writer.register_schema(record.name, record.encoding, record.data)
                    elif isinstance(record, Channel) and record.id not in channel_ids:
                        if record.schema_id != 0 and record.schema_id not in schema_ids:
                            break  # a channel without its schema: the file is corrupt from here on
                        channel_ids[record.id] = writer.register_channel(
                            record.topic, record.message_encoding, schema_ids.get(record.schema_id, 0),
                            dict(record.metadata))
                    elif isinstance(record, Message):
                        if record.channel_id not in channel_ids:
                            break
                        writer.add_message(channel_ids[record.channel_id], record.log_time, record.data,
                                           record.publish_time, record.sequence)
                        messages += 1
                    elif isinstance(record, Attachment):
                        writer.add_attachment(record.create_time, record.log_time, record.name,
                                              record.media_type, record.data)
                    elif isinstance(record, Metadata):
                        writer.add_metadata(record.name, dict(record.metadata))
                    intact = f.tell()  # the top-level record read so far is whole
                if writer is None:
                    raise InputError("not an MCAP file (no header record after the magic bytes)", where=str(path))
                writer.finish()
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
            os.replace(tmp, out)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    return Recovered(out=out, messages=messages, channels=len(channel_ids), intact_bytes=intact,
                     torn_bytes=max(0, size - intact))
