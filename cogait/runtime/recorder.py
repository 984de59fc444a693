"""Lossless session recording as MCAP: chunked, with CRCs, flushed at least once a second by a writer thread that
the loop never waits for.

The server's monitor hands the writer blocks of the loop's signal rows through a bounded queue; a block that finds
the queue full is dropped and counted (the count is written into the recording every second and shown on the
dashboard). Inside: the software version, the git commit, the resolved configuration and the random seed (a
metadata record), one JSON message per cycle on ``/signals`` with the layout's channel names, the faults on
``/faults``, each stride's adaptation on ``/strides`` and the recorder's own counts on ``/recorder``. JSON with
a JSON Schema per channel is what Foxglove opens without a plugin.
"""

from __future__ import annotations

import json
import os
import queue
import threading
import time
from pathlib import Path

import numpy as np
from mcap.writer import CompressionType, Writer

from cogait import __version__
from cogait.layout import Layout
from cogait.provenance import git_commit
from cogait.runtime.faults import LOG
from cogait.runtime.strict_json import json_text

FLUSH_EVERY_S = 1.0


def _object(title: str, properties: dict[str, tuple]) -> dict:
    """A JSON Schema of an object of ``properties`` {name: (JSON type, description)}, each declared: Foxglove
    builds its fields from the properties, and refuses an object schema without them, or a property without a
    single type (a null, as the stride's error without one, is read as a value left out)."""
    return {"type": "object", "title": title, "properties": {
        name: {"type": kind, "description": text} if kind != "array" else
        {"type": "array", "items": {"type": "number"}, "description": text}
        for name, (kind, text) in properties.items()}}


def signal_schema(layout: Layout) -> dict:
    """/signals: one number per channel of the layout, its unit as the description."""
    return _object(layout.name, {name: ("number", unit) for name, unit in zip(layout.names, layout.units,
                                                                              strict=True)})


#: the schemas of the event topics, as the server hands their messages to the recorder
EVENT_SCHEMAS = {
    "/faults": _object("fault", {
        "code": ("string", "the fault's code (the README's fault table)"),
        "time_s": ("number", "s, session time"), "cycle": ("integer", "the loop's cycle"),
        "detail": ("string", "what was seen"), "priority": ("string", "high, medium or low (IEC 60601-1-8)"),
        "action": ("string", "what the supervisor did")}),
    "/strides": _object("stride", {
        "stride": ("integer", "the stride's number"), "duration_s": ("number", "s"),
        "params": ("array", "the reference's parameters from the next stride on: a1 c1 d1 a2 c2 d2 (d in rad)"),
        "error": ("string", "why the adaptation failed (null when it did not)"),
        "time_s": ("number", "s, session time of the last cycle recorded")}),
    "/recorder": _object("recorder", {
        "records": ("integer", "records written, this one included"),
        "dropped": ("integer", "records dropped (the queue was full)"),
        "overruns": ("integer", "loop cycles that started more than half a period late")}),
}


class Recorder:
    """Records one session into ``directory``/session-<time>.mcap; :meth:`put` never blocks."""

    def __init__(self, directory: Path, signals: Layout, config_mapping: dict, seed: int, queue_blocks: int = 256):
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        self.path = directory / time.strftime("session-%Y%m%d-%H%M%S.mcap")
        self.signals = signals
        self.records = 0
        self.dropped = 0
        self.flushes = 0
        self.overruns = 0
        self.flushed_records = 0  # records on disk at the last flush
        self._queue: queue.Queue = queue.Queue(maxsize=queue_blocks)
        self._stream = open(self.path, "wb")  # noqa: SIM115 - the writer thread owns it until close()
        # zstd per chunk: the per-cycle JSON shrinks about tenfold for a few ms of the writer thread a second
        self._writer = Writer(self._stream, chunk_size=256 * 1024, compression=CompressionType.ZSTD,
                              enable_crcs=True, enable_data_crcs=True)
        self._writer.start(profile="", library=f"cogait {__version__}")
        self._writer.add_metadata("cogait", {"version": __version__, "git_commit": git_commit() or "",
                                             "config": json.dumps(config_mapping), "seed": str(seed)})
        self._signals = self._channel("/signals", signal_schema(signals))
        self._events = {topic: self._channel(topic, schema) for topic, schema in EVENT_SCHEMAS.items()}
        self._writer.flush()
        self._last_ns = 0
        self.error: str | None = None  # what stopped the writer (a full disk), shown in the status
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True, name="cogait-recorder")
        self._thread.start()

    def _channel(self, topic: str, schema: dict) -> int:
        schema_id = self._writer.register_schema(schema["title"], "jsonschema", json.dumps(schema).encode())
        return self._writer.register_channel(topic, "json", schema_id)

    def put(self, rows: np.ndarray) -> None:
        """A block of signal rows (rows, channels); dropped and counted when the queue is full (or the writer
        has stopped)."""
        if self.error is not None:
            self.dropped += rows.shape[0]
            return
        try:
            self._queue.put_nowait(("rows", rows))
        except queue.Full:
            self.dropped += rows.shape[0]

    def event(self, topic: str, payload: dict) -> None:
        try:
            self._queue.put_nowait((topic, payload))
        except queue.Full:
            self.dropped += 1

    def _run(self) -> None:
        try:
            self._write()
        except Exception as error:  # the session goes on without its recording, and says so
            self.error = f"{type(error).__name__}: {error}"
            LOG.error("recording stopped: %s", self.error)

    def _write(self) -> None:
        names = self.signals.names
        last_flush = time.monotonic()
        while True:
            try:
                kind, payload = self._queue.get(timeout=0.1)
            except queue.Empty:
                kind = None
            if kind == "rows":
                for row in payload.tolist():
                    t_ns = int(row[1] * 1e9)
                    data = json_text(dict(zip(names, row, strict=True))).encode()
                    self._writer.add_message(self._signals, log_time=t_ns, data=data, publish_time=t_ns)
                    self.records += 1
                    self._last_ns = t_ns
            elif kind is not None:
                t_ns = int(payload.get("time_s", 0.0) * 1e9)
                self._writer.add_message(self._events[kind], log_time=t_ns, data=json_text(payload).encode(),
                                         publish_time=t_ns)
                self._last_ns = max(self._last_ns, t_ns)
                self.records += 1
            now = time.monotonic()
            stopping = self._stop.is_set() and self._queue.empty()
            if now - last_flush >= FLUSH_EVERY_S or stopping:
                self._write_counts()
                self._writer.flush()
                os.fsync(self._stream.fileno())
                self.flushes += 1
                self.flushed_records = self.records
                last_flush = now
            if stopping:
                return

    def _write_counts(self) -> None:
        t_ns = self._last_ns  # the session's time, as every other message
        payload = {"records": self.records + 1, "dropped": self.dropped, "overruns": self.overruns}
        self._writer.add_message(self._events["/recorder"], log_time=t_ns, data=json.dumps(payload).encode(),
                                 publish_time=t_ns)
        self.records += 1

    def close(self) -> None:
        """Write what is queued, the summary and the footer (what a failed writer left stays as it is)."""
        self._stop.set()
        self._thread.join()
        try:
            if self.error is None:
                self._writer.finish()
        finally:
            self._stream.close()
