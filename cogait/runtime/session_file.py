"""Reading a session's recording back: ``cogait session summary`` and ``cogait session export``.

The file is read in order, record by record, each whole record checked (a chunk's CRC, its decompression, its
records' structure and JSON) before any of its messages is kept, and the data section's CRC at its end. How it
ends is one of:

- ``complete``: a footer, every check passed;
- ``recording_failed``: the recorder's last count carries the error that stopped it (a full disk) and the
  session time it failed; the file was closed properly after it (its reserve's room);
- ``cut_short``: the file ends inside a record, or before its footer (the server killed, the machine off): read up
  to its last complete record, which is everything up to the recorder's last flush;
- ``corrupt``: a record that is all there fails its check (a flipped byte): read up to the record before it.

``end_byte`` is the offset of the first record that could not be read. A file of which nothing can be read is a
ConfigError.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Message,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.stream_reader import breakup_chunk
from mcap.writer import MCAP0_MAGIC

from cogait.errors import ConfigError
from cogait.runtime.recorder import INTEGER_CHANNELS, event_schemas
from cogait.runtime.shared import STATES

try:
    from zstandard import ZstdError
except ImportError:  # pragma: no cover - mcap reads zstd chunks with it; without it every chunk is unreadable
    ZstdError = McapError

#: what a record that is all there but wrong raises while it is parsed and checked
_BAD = (McapError, ValueError, KeyError, IndexError, TypeError, EOFError, struct.error, ZstdError, MemoryError)
#: a chunk's largest plausible uncompressed size (the recorder's are 256 kiB): a flipped size must not allocate GBs
_MAX_CHUNK = 256 * 2**20
_READERS = {Opcode.HEADER: Header.read, Opcode.SCHEMA: Schema.read, Opcode.CHANNEL: Channel.read,
            Opcode.CHUNK: Chunk.read, Opcode.MESSAGE_INDEX: MessageIndex.read, Opcode.CHUNK_INDEX: ChunkIndex.read,
            Opcode.ATTACHMENT: Attachment.read, Opcode.ATTACHMENT_INDEX: AttachmentIndex.read,
            Opcode.STATISTICS: Statistics.read, Opcode.METADATA: Metadata.read,
            Opcode.METADATA_INDEX: MetadataIndex.read, Opcode.SUMMARY_OFFSET: SummaryOffset.read,
            Opcode.DATA_END: DataEnd.read, Opcode.FOOTER: Footer.read}


@dataclass
class Recording:
    """What a recording holds: its metadata, the signal rows in order (with each channel's unit and JSON type), the
    faults, strides and commands, the recorder's last counts, the schemas by topic, and how the file ends."""

    metadata: dict = field(default_factory=dict)
    channels: list[str] = field(default_factory=list)
    units: list[str] = field(default_factory=list)
    kinds: list[str] = field(default_factory=list)
    rows: list[list] = field(default_factory=list)
    faults: list[dict] = field(default_factory=list)
    strides: list[dict] = field(default_factory=list)
    commands: list[dict] = field(default_factory=list)
    counts: dict = field(default_factory=dict)
    schemas: dict = field(default_factory=dict)
    records: int = 0
    complete: bool = False  # a footer was read
    end: str = "cut_short"
    end_byte: int | None = None
    error: str | None = None  # why the reading stopped before a footer, or what its last check found

    @property
    def failure(self) -> dict | None:
        """{"time_s", "error"} when the recording failed (the recorder's last count says so), else None."""
        error = self.counts.get("error")
        return None if not error else {"time_s": self.counts.get("time_s"), "error": error}


class _Exact(io.BytesIO):
    """A record's body: a read past its end is an error (mcap's reader would return fewer bytes)."""

    def read(self, n: int = -1) -> bytes:
        data = super().read(n)
        if n is not None and 0 <= n != len(data):
            raise EOFError(f"a field runs past its record's end ({n} bytes wanted, {len(data)} left)")
        return data


def _parse(opcode: int, body: bytes):
    if opcode == Opcode.MESSAGE:
        return Message.read(ReadDataStream(_Exact(body)), len(body))
    reader = _READERS.get(opcode)
    if reader is None:  # cogait writes none: a flipped opcode, not a newer writer's record
        raise ValueError(f"a record of unknown opcode {opcode:#04x}")
    return reader(ReadDataStream(_Exact(body)))


def _unpack(record) -> list:
    if not isinstance(record, Chunk):
        return [record]
    if record.uncompressed_size > _MAX_CHUNK:
        raise ValueError(f"a chunk of {record.uncompressed_size} bytes uncompressed")
    return breakup_chunk(record, validate_crc=True)


class _Reader:
    """Files one whole record's contents into the recording, all or nothing."""

    def __init__(self, out: Recording):
        self.out = out
        self.topics: dict[int, str] = {}
        self.schemas: dict[int, dict] = {}

    def take(self, records: list) -> None:
        out = self.out
        staged: list[tuple[str | None, dict]] = []
        topics, schemas = dict(self.topics), dict(self.schemas)
        metadata = None
        for record in records:
            if isinstance(record, Metadata) and record.name == "cogait":
                metadata = dict(record.metadata)
            elif isinstance(record, Schema) and record.encoding == "jsonschema":
                schemas[record.id] = json.loads(record.data)
            elif isinstance(record, Channel):
                topics[record.id] = record.topic
                if record.schema_id in schemas:
                    out.schemas.setdefault(record.topic, schemas[record.schema_id])
            elif isinstance(record, Message):
                staged.append((topics.get(record.channel_id), json.loads(record.data)))
        channels = self._channels(out.schemas.get("/signals"))
        rows = [[payload.get(name) for name in channels] for topic, payload in staged if topic == "/signals"]
        # all checked: keep it
        self.topics, self.schemas = topics, schemas
        if metadata is not None:
            out.metadata = metadata
        out.rows += rows
        out.records += len(staged)
        lists = {"/faults": out.faults, "/strides": out.strides, "/commands": out.commands}
        for topic, payload in staged:
            if topic in lists:
                lists[topic].append(payload)
            elif topic == "/recorder":
                out.counts = payload

    def _channels(self, schema: dict | None) -> list[str]:
        out = self.out
        if schema is not None and not out.channels:
            properties = schema.get("properties", {})
            out.channels = list(properties)
            # the unit is the property's "unit"; a recording made before it had the unit as the description
            out.units = [p.get("unit", p.get("description", "")) for p in properties.values()]
            out.kinds = [p.get("type", "number") for p in properties.values()]
        return out.channels


def read_recording(path: Path) -> Recording:
    """Read ``path`` in order, as far as it is whole (ConfigError if nothing of a recording can be read)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError("FILE", str(path), "an existing MCAP recording")
    out = Recording()
    try:
        _read(path, out)
    except OSError as error:
        out.end, out.error = "corrupt", f"{type(error).__name__}: {error}"
    if out.end != "complete" and (not out.metadata or (out.end == "corrupt" and out.records == 0)):
        at = "" if out.end_byte is None else f" at byte {out.end_byte}"
        raise ConfigError("FILE", str(path), f"an MCAP recording of cogait ({out.end.replace('_', ' ')}{at}: "
                                             f"{out.error})")
    if out.failure is not None and out.end == "complete":
        out.end = "recording_failed"
    return out


def _read(path: Path, out: Recording) -> None:
    size = path.stat().st_size
    reader = _Reader(out)
    with open(path, "rb") as stream:
        if stream.read(len(MCAP0_MAGIC)) != MCAP0_MAGIC:
            out.end, out.end_byte, out.error = "corrupt", 0, "no MCAP magic at the start"
            return
        stream.seek(size - len(MCAP0_MAGIC))
        # a file whose end is whole (a footer's magic) was not cut short: a record that runs past it is corrupt
        finished = size >= 2 * len(MCAP0_MAGIC) and stream.read(len(MCAP0_MAGIC)) == MCAP0_MAGIC
        stream.seek(len(MCAP0_MAGIC))
        offset, crc, summary_crc, in_data = len(MCAP0_MAGIC), zlib.crc32(MCAP0_MAGIC), 0, True
        while True:
            head = stream.read(9)
            if len(head) < 9:
                ending = "the file ends before its footer" if not head else "the file ends inside a record"
                _stop(out, "corrupt" if finished else "cut_short", offset, ending)
                return
            opcode, length = struct.unpack("<BQ", head)
            body = stream.read(length) if length <= size - offset - 9 else b""
            if len(body) < length:
                _stop(out, "corrupt" if finished else "cut_short", offset,
                      f"a record of {length} bytes, {size - offset - 9} left in the file")
                return
            try:
                record = _parse(opcode, body)
                if isinstance(record, DataEnd):
                    if record.data_section_crc not in (0, crc):
                        raise ValueError("the data section's CRC does not match: a byte before it changed")
                    in_data = False
                elif isinstance(record, Footer):
                    expected = zlib.crc32(head + body[:16], summary_crc)
                    if record.summary_start and record.summary_crc not in (0, expected):
                        raise ValueError("the summary section's CRC does not match")
                if in_data:
                    reader.take(_unpack(record))
            except _BAD as error:
                _stop(out, "corrupt", offset, f"{type(error).__name__}: {error}")
                return
            if in_data:
                crc = zlib.crc32(body, zlib.crc32(head, crc))
            elif not isinstance(record, DataEnd | Footer):
                summary_crc = zlib.crc32(body, zlib.crc32(head, summary_crc))
            offset += 9 + length
            if isinstance(record, Footer):
                out.complete = True
                if stream.read(len(MCAP0_MAGIC)) != MCAP0_MAGIC:
                    _stop(out, "cut_short", offset, "the file ends inside its closing magic")
                    return
                out.end = "complete"
                return


def _stop(out: Recording, end: str, offset: int, error: str) -> None:
    out.end, out.end_byte, out.error = end, offset, error


def summary(recording: Recording) -> dict:
    """The contract's summary: duration_s, cycles, records, dropped, faults, overruns (and more)."""
    rows = recording.rows
    names = recording.channels
    time_col = names.index("time") if "time" in names else None
    duration = rows[-1][time_col] - rows[0][time_col] if rows and time_col is not None else 0.0
    seed = recording.metadata.get("seed")
    offset = recording.metadata.get("clock_offset_ns")
    return {
        "duration_s": duration,
        "cycles": len(rows),
        "records": recording.records,
        "dropped": int(recording.counts.get("dropped", 0)),
        "faults": recording.faults,
        "overruns": int(recording.counts.get("overruns", 0)),
        "strides": len(recording.strides),
        "commands": len(recording.commands),
        "complete": recording.complete,
        "end": recording.end,
        "end_byte": recording.end_byte,
        "read_error": recording.error,
        "recording_failed": recording.failure,
        "clock_offset_ns": int(offset) if offset is not None else None,
        "cogait_version": recording.metadata.get("version"),
        "git_commit": recording.metadata.get("git_commit"),
        "seed": int(seed) if seed is not None and seed.lstrip("-").isdigit() else seed,
        "config": json.loads(recording.metadata["config"]) if "config" in recording.metadata else None,
    }


def ending_text(result: dict) -> str:
    """How the file ends, as the summary's line says it ('' when it is complete)."""
    failed = result.get("recording_failed")
    at = result.get("end_byte")
    if failed is not None:
        text = f"recording failed at {failed['time_s']:.3f} s: {failed['error']}"
        return text if result["complete"] else f"{text}; then cut short at byte {at}"
    if result["end"] == "cut_short":
        return f"cut short at byte {at} ({result['read_error']}): read up to its last flush"
    if result["end"] == "corrupt":
        return f"corrupt at byte {at} ({result['read_error']}): kept the {result['records']} records before it"
    return ""


# -- CSV ------------------------------------------------------------------------------------------------------------
def _header(name: str, unit: str) -> str:
    return f"{name} [{unit}]" if unit and unit != "1" else name


def _integer(value):
    return int(value) if isinstance(value, float) and value.is_integer() else value


def _cell(value):
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    return json.dumps(value) if isinstance(value, list | dict) else value


def _stride_params(schema: dict) -> list[tuple[str, str]]:
    """The names and SI units of a stride's params: the schema's, or those its description lists (a recording
    made before the names were declared: "...: a1 c1 d1 a2 c2 d2 (d in rad)")."""
    field = schema.get("properties", {}).get("params", {})
    if "names" in field:
        return list(zip(field["names"], field.get("units", [""] * len(field["names"])), strict=True))
    found = re.search(r": ([a-z]\w*(?: [a-z]\w*)*) \((\w+) in (\w+)\)", field.get("description", ""))
    if not found:
        return []
    names, prefix, unit = found.group(1).split(), found.group(2), found.group(3)
    return [(name, unit if name.startswith(prefix) else "") for name in names]


def _signals_csv(recording: Recording, path: Path) -> None:
    names, units = recording.channels, recording.units or [""] * len(recording.channels)
    kinds = recording.kinds or ["number"] * len(names)
    ints = [i for i, (name, kind) in enumerate(zip(names, kinds, strict=True))
            if kind == "integer" or name in INTEGER_CHANNELS]
    state = names.index("state") if "state" in names else None
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow([_header(n, "" if i == state else u) for i, (n, u) in enumerate(zip(names, units,
                                                                                            strict=True))])
        for row in recording.rows:
            row = list(row)
            for i in ints:
                row[i] = _integer(row[i])
            if state is not None and isinstance(row[state], int) and 0 <= row[state] < len(STATES):
                row[state] = STATES[row[state]]
            writer.writerow([_cell(v) for v in row])


def _events_csv(items: list[dict], schema: dict, path: Path) -> None:
    properties = schema.get("properties", {})
    keys = list(properties) + sorted({k for item in items for k in item} - set(properties))
    params = _stride_params(schema) if "params" in properties else []
    columns: list[tuple[str, str]] = []  # (header, key)
    for key in keys:
        if key == "params" and params:
            columns += [(_header(n, "deg" if u == "rad" else u), f"params.{i}") for i, (n, u) in enumerate(params)]
        else:
            columns.append((_header(key, properties.get(key, {}).get("unit", "")), key))
    ints = {k for k, p in properties.items() if p.get("type") == "integer"}
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow([header for header, _ in columns])
        for item in items:
            values = item.get("params") or []
            line = []
            for _, key in columns:
                if key.startswith("params."):
                    i = int(key.split(".")[1])
                    value = values[i] if i < len(values) else None
                    # degrees at the edges: a parameter in rad is written in deg
                    if params[i][1] == "rad" and isinstance(value, int | float):
                        value = math.degrees(value)
                else:
                    value = item.get(key)
                    value = _integer(value) if key in ints else value
                line.append(_cell(value))
            writer.writerow(line)


def export_csv(recording: Recording, folder: Path) -> list[Path]:
    """signals.csv (one row a cycle, the layout's channel names, the state by name), faults.csv, strides.csv (one
    column a parameter, d in deg) and commands.csv into ``folder``; each header with its unit in brackets."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "signals.csv"
    _signals_csv(recording, path)
    written = [path]
    defaults = event_schemas()
    for topic, items in (("/faults", recording.faults), ("/strides", recording.strides),
                         ("/commands", recording.commands)):
        path = folder / f"{topic[1:]}.csv"
        _events_csv(items, recording.schemas.get(topic, defaults[topic]), path)
        written.append(path)
    return written
