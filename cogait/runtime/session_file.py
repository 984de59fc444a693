"""Reading a session's recording back: ``cogait session summary`` and ``cogait session export``.

A recording cut short (the server killed, the machine off) has no summary section and ends mid-record; it is
read in order up to its last complete chunk, with every CRC checked, which is everything up to the recorder's
last flush.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from cogait.errors import ConfigError


@dataclass
class Recording:
    """What a recording holds: its metadata, the signal rows in order, the faults and strides, the recorder's
    last counts, and whether it ended properly (a footer)."""

    metadata: dict = field(default_factory=dict)
    channels: list[str] = field(default_factory=list)
    rows: list[list[float]] = field(default_factory=list)
    faults: list[dict] = field(default_factory=list)
    strides: list[dict] = field(default_factory=list)
    counts: dict = field(default_factory=dict)
    records: int = 0
    complete: bool = False
    error: str | None = None


def read_recording(path: Path) -> Recording:
    """Read ``path`` in order, as far as it is whole (ConfigError if it is not an MCAP file at all)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError("FILE", str(path), "an existing MCAP recording")
    out = Recording()
    topics: dict[int, str] = {}
    with open(path, "rb") as stream:
        reader = StreamReader(stream, validate_crcs=True)
        try:
            for record in reader.records:
                if isinstance(record, Metadata) and record.name == "cogait":
                    out.metadata = dict(record.metadata)
                elif isinstance(record, Schema) and not out.channels and record.encoding == "jsonschema":
                    properties = json.loads(record.data).get("properties", {})
                    if properties:
                        out.channels = list(properties)
                elif isinstance(record, Channel):
                    topics[record.id] = record.topic
                elif isinstance(record, Message):
                    out.records += 1
                    topic = topics.get(record.channel_id)
                    payload = json.loads(record.data)
                    if topic == "/signals":
                        out.rows.append([payload[name] for name in out.channels])
                    elif topic == "/faults":
                        out.faults.append(payload)
                    elif topic == "/strides":
                        out.strides.append(payload)
                    elif topic == "/recorder":
                        out.counts = payload
                elif isinstance(record, Footer):
                    out.complete = True
        except (McapError, ValueError, KeyError, EOFError, OSError) as error:
            if out.records == 0 and not out.metadata:
                raise ConfigError("FILE", str(path), f"an MCAP recording of cogait ({error})") from None
            out.error = f"{type(error).__name__}: {error}"
    return out


def summary(recording: Recording) -> dict:
    """The contract's summary: duration_s, cycles, records, dropped, faults, overruns (and more)."""
    rows = recording.rows
    names = recording.channels
    time_col = names.index("time") if "time" in names else None
    duration = rows[-1][time_col] - rows[0][time_col] if rows and time_col is not None else 0.0
    return {
        "duration_s": duration,
        "cycles": len(rows),
        "records": recording.records,
        "dropped": int(recording.counts.get("dropped", 0)),
        "faults": recording.faults,
        "overruns": int(recording.counts.get("overruns", 0)),
        "strides": len(recording.strides),
        "complete": recording.complete,
        "truncated_at": recording.error,
        "cogait_version": recording.metadata.get("version"),
        "git_commit": recording.metadata.get("git_commit"),
        "seed": recording.metadata.get("seed"),
        "config": json.loads(recording.metadata["config"]) if "config" in recording.metadata else None,
    }


def export_csv(recording: Recording, folder: Path) -> list[Path]:
    """signals.csv (one row a cycle, the layout's channel names), faults.csv and strides.csv into ``folder``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    path = folder / "signals.csv"
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(recording.channels)
        writer.writerows(recording.rows)
    written.append(path)
    for name, items in (("faults", recording.faults), ("strides", recording.strides)):
        path = folder / f"{name}.csv"
        keys = sorted({key for item in items for key in item}) or ["none"]
        with open(path, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=keys)
            writer.writeheader()
            for item in items:
                writer.writerow({k: json.dumps(v) if isinstance(v, list | dict) else v for k, v in item.items()})
        written.append(path)
    return written
