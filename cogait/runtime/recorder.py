"""Lossless session recording as MCAP: chunked, with CRCs, flushed and fsynced at least once a second by a writer
thread that the loop never waits for.

The server's monitor hands the writer blocks of the loop's signal rows through a bounded queue; a block that finds
the queue full is dropped and counted (the count is written into the recording every second and shown on the
dashboard). Inside: the software version, the git commit, the resolved configuration, the random seed and the clock
offset (a metadata record), one JSON message per cycle on ``/signals`` with the layout's channel names, the faults on
``/faults``, each stride's adaptation on ``/strides``, the therapist's commands on ``/commands`` and the recorder's
own counts on ``/recorder``. JSON with a JSON Schema per channel is what Foxglove opens without a plugin.

Time: each message's ``log_time`` and ``publish_time`` are Unix-epoch nanoseconds, so that Foxglove shows the day
and the file lines up with a video. A row's is its cycle's ``start`` (the loop's monotonic clock) plus the offset
``time.time_ns() - time.perf_counter_ns()`` measured once when the recorder starts (the metadata's
``clock_offset_ns``): one offset, so a wall-clock step during the session does not bend the timeline. An event's
session time (``time_s``) is mapped through the latest row's (time, start) pair. The session time itself stays in
each message: a row's ``time``, an event's ``time_s``.

A failed write (a full disk) stops the recording, never blocks the loop: :attr:`Recorder.error` says why,
``on_failure`` is called once (the host raises RECORDING_FAILED), and all that comes from then on is dropped and
counted. The file is then cut back to its last
flush (a record boundary) and closed properly in the room of a reserve file, preallocated at the start and freed
on failure (a database's trick): a ``/faults`` RECORDING_FAILED message, a last ``/recorder`` message with the true
counts, the error and the session time it failed, and a footer. ``close()`` rewrites that tail with the final
counts. If even the reserve's room does not take it, the file stays as its last flush left it.
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import queue
import threading
import time
import zlib
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.records import Channel, DataEnd, Footer, Message, Schema
from mcap.writer import MCAP0_MAGIC, CompressionType, Writer

from cogait import __version__
from cogait.layout import Layout
from cogait.provenance import git_commit
from cogait.runtime.faults import LOG, Fault
from cogait.runtime.shared import STATES
from cogait.runtime.strict_json import json_text

FLUSH_EVERY_S = 1.0
#: the room kept for the failure's last records: two schemas and channels, two messages and a footer take ~3 kB
RESERVE_BYTES = 64 * 1024
#: signal channels that are counts or codes: written as JSON integers
INTEGER_CHANNELS = frozenset({"cycle", "state", "stride"})
STATE_TEXT = "the session state: " + ", ".join(f"{i} {name}" for i, name in enumerate(STATES))


def _object(title: str, properties: dict[str, tuple]) -> dict:
    """A JSON Schema of an object of ``properties`` {name: (JSON type, description[, unit[, extra keywords]])},
    each declared: Foxglove builds its fields from the properties, and refuses an object schema without them, or
    a property without a single type (a null, as the stride's error without one, is read as a value left out).
    ``unit`` is an annotation keyword (JSON Schema ignores unknown ones) that the CSV export puts in its headers."""
    out = {}
    for name, (kind, text, *more) in properties.items():
        field = {"type": kind, "description": text}
        if kind == "array":
            field["items"] = {"type": "number"}
        if more and more[0]:
            field["unit"] = more[0]
        if len(more) > 1:
            field |= more[1]
        out[name] = field
    return {"type": "object", "title": title, "properties": out}


def signal_schema(layout: Layout) -> dict:
    """/signals: one number per channel of the layout (an integer for counts and codes), its unit as the
    description."""
    return _object(layout.name, {
        name: ("integer" if name in INTEGER_CHANNELS else "number", STATE_TEXT if name == "state" else unit, unit)
        for name, unit in zip(layout.names, layout.units, strict=True)})


def event_schemas(stride_params: Sequence[tuple[str, str]] = ()) -> dict[str, dict]:
    """The schemas of the event topics, as the server hands their messages to the recorder; ``stride_params``:
    the name and SI unit of each of the reference's parameters (the device's), in the order of a stride's
    ``params``."""
    if stride_params:
        names = [name for name, _ in stride_params]
        listed = ", ".join(f"{name} [{unit}]" for name, unit in stride_params)
        params = ("array", f"the reference's parameters from the next stride on: {listed}", "",
                  {"names": names, "units": [unit for _, unit in stride_params]})
    else:
        params = ("array", "the reference's parameters from the next stride on, in the device's order")
    return {
        "/faults": _object("fault", {
            "code": ("string", "the fault's code (the README's fault table)"),
            "time_s": ("number", "s, session time", "s"), "cycle": ("integer", "the loop's cycle"),
            "detail": ("string", "what was seen"), "priority": ("string", "high, medium or low (IEC 60601-1-8)"),
            "action": ("string", "what the supervisor did")}),
        "/strides": _object("stride", {
            "stride": ("integer", "the stride's number"), "duration_s": ("number", "s", "s"),
            "params": params,
            "error": ("string", "why the adaptation failed (null when it did not)"),
            "time_s": ("number", "s, session time of the last cycle recorded", "s")}),
        "/commands": _object("command", {
            "time_s": ("number", "s, session time of the last cycle recorded when the command came", "s"),
            "cmd": ("string", "the command: start, stop, estop, reset, set, adaptation"),
            "key": ("string", "what a set changes (adaptation.w, gains.<...>, bounds.<param>.<low|high>); null "
                              "for the other commands"),
            "value": ("string", "the value asked for, always as text: a number as written in JSON (0.5), true or "
                                "false, a string as it is; null when the command has none"),
            "outcome": ("string", "accepted, or the refusal's HTTP status and message (409 start: refused ...)"),
            "source": ("string", "who sent it: operator, observer, estop-listener, loop ...")}),
        "/recorder": _object("recorder", {
            "records": ("integer", "records written, this one included"),
            "dropped": ("integer", "records dropped (the queue was full, or the recording had failed)"),
            "overruns": ("integer", "loop cycles that started more than half a period late"),
            "time_s": ("number", "s, session time of the last cycle written (when it failed, if it did)", "s"),
            "error": ("string", "why the recording failed (a full disk); null while it has not")}),
    }


def command_payload(time_s: float, cmd: str, outcome: str, source: str, key: str | None = None,
                    value=None) -> dict:
    """A /commands message (see its schema): ``value`` as text, ``outcome`` "accepted" or "<status> <message>"."""
    return {"time_s": float(time_s), "cmd": cmd, "key": key, "value": _value_text(value), "outcome": outcome,
            "source": source}


def _value_text(value) -> str | None:
    return value if value is None or isinstance(value, str) else json_text(value)


def session_stem() -> str:
    """The file name of a session started now, before its suffix."""
    return time.strftime("session-%Y%m%d-%H%M%S")


def open_exclusive(path: Path):
    """The default opener: a new file, unbuffered (what reached the disk is known to the byte); FileExistsError
    when there is one."""
    return open(path, "xb", buffering=0)  # noqa: SIM115 - the recorder owns it until close()


class _Sink:
    """What the MCAP writer writes into: bytes held in memory until :meth:`commit` writes and fsyncs them, so that
    the file's committed length is always a record boundary to cut back to after a failed write."""

    def __init__(self, stream):
        self.stream = stream
        self.committed = 0
        self.crc = 0  # of the committed bytes: the data section's CRC while no summary is written
        self._pending: list[bytes] = []
        self._size = 0

    def write(self, data) -> int:
        self._pending.append(bytes(data))
        self._size += len(data)
        return len(data)

    def tell(self) -> int:
        return self.committed + self._size

    def flush(self) -> None:
        """The writer's flush: nothing reaches the file before :meth:`commit`."""

    def commit(self) -> None:
        data = b"".join(self._pending)
        self._pending, self._size = [], 0
        view, done = memoryview(data), 0
        while done < len(data):
            written = self.stream.write(view[done:])
            if not written:
                raise OSError(errno.EIO, "the recording's file took no bytes")
            done += written
        os.fsync(self.stream.fileno())
        self.crc = zlib.crc32(data, self.crc)
        self.committed += len(data)

    def cut(self, length: int, crc: int) -> None:
        """Forget what was not committed, and cut the file back to ``length`` bytes (of CRC ``crc``)."""
        self._pending, self._size = [], 0
        self.stream.truncate(length)
        self.stream.seek(length)
        self.committed, self.crc = length, crc


class Recorder:
    """Records one session into a new ``directory``/session-<time>[-n].mcap; :meth:`put` and :meth:`event` never
    block.

    ``on_failure(text)`` is called once when writing fails (from the writer thread, or from :meth:`close`);
    ``stride_params`` names the device's reference parameters with their SI units (for /strides); ``opener`` opens
    a new file exclusively (FileExistsError when it exists; the tests give one whose disk fills)."""

    def __init__(self, directory: Path, signals: Layout, config_mapping: dict, seed: int, queue_blocks: int = 256,
                 *, on_failure: Callable[[str], None] | None = None,
                 stride_params: Sequence[tuple[str, str]] = (), opener: Callable[[Path], object] = open_exclusive,
                 reserve_bytes: int = RESERVE_BYTES):
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        self.signals = signals
        self.on_failure = on_failure
        self.records = self.dropped = self.flushes = self.overruns = 0
        self.flushed_records = 0  # records on disk at the last flush
        self.error: str | None = None  # what stopped the writer (a full disk), shown in the status
        self._counts = threading.Lock()  # dropped is counted by the monitor, the API's threads and the writer
        self._queue: queue.Queue = queue.Queue(maxsize=queue_blocks)
        self.path, stream = self._create(directory, opener)
        try:
            self._reserve = self._make_reserve(self.path, opener, reserve_bytes)
        except BaseException:
            stream.close()
            self.path.unlink(missing_ok=True)
            raise
        self._sink = _Sink(stream)
        self.clock_offset_ns = time.time_ns() - time.perf_counter_ns()
        names = signals.names
        self._time_col, self._start_col, self._cycle_col = (names.index(n) if n in names else None
                                                            for n in ("time", "start", "cycle"))
        self._int_cols = [i for i, name in enumerate(names) if name in INTEGER_CHANNELS]
        self._last_row: tuple[float, float] | None = None  # (session time, monotonic start [s]) of the latest row
        self._last_cycle = 0
        self._tail: tuple[int, int, bytes] | None = None  # after a failure: (offset, CRC before, the tail's bytes)
        self._closed = False
        # zstd per chunk: the per-cycle JSON shrinks about tenfold for a few ms of the writer thread a second
        self._writer = Writer(self._sink, chunk_size=256 * 1024, compression=CompressionType.ZSTD,
                              enable_crcs=True, enable_data_crcs=True)
        self._writer.start(profile="", library=f"cogait {__version__}")
        self._writer.add_metadata("cogait", {
            "version": __version__, "git_commit": git_commit() or "", "config": json.dumps(config_mapping),
            "seed": str(int(seed)), "clock_offset_ns": str(self.clock_offset_ns),
            "clock": "log_time and publish_time: Unix-epoch ns, a cycle's start on the monotonic clock + "
                     "clock_offset_ns; the session time is each message's time or time_s"})
        self._schemas: dict[str, tuple[int, int, dict]] = {}  # topic -> (schema id, channel id, schema)
        self._signals = self._channel("/signals", signal_schema(signals))
        self._events = {topic: self._channel(topic, schema) for topic, schema in event_schemas(stride_params).items()}
        try:
            self._writer.flush()
            self._sink.commit()
        except OSError:
            self._release_reserve()
            stream.close()
            self.path.unlink(missing_ok=True)
            raise
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True, name="cogait-recorder")
        self._thread.start()

    @staticmethod
    def _create(directory: Path, opener) -> tuple[Path, object]:
        # two sessions started in the same second get -2, -3 ...: a file is never opened over another
        stem = session_stem()
        for n in range(1, 1000):
            path = directory / (f"{stem}.mcap" if n == 1 else f"{stem}-{n}.mcap")
            try:
                return path, opener(path)
            except FileExistsError:
                continue
        raise FileExistsError(errno.EEXIST, f"no free session file name in {directory}", f"{stem}-999.mcap")

    @staticmethod
    def _make_reserve(path: Path, opener, size: int):
        """``size`` random bytes (incompressible, so that every filesystem allocates them) in a file beside
        ``path``, unlinked at once: its room stays taken while it is open, and a killed session leaves nothing."""
        if size <= 0:
            return None
        reserve = path.with_name(path.name + ".reserve")
        try:
            stream = opener(reserve)
        except FileExistsError:  # a leftover of a session whose recording is gone: its room is ours now
            reserve.unlink()
            stream = opener(reserve)
        try:
            reserve.unlink()
            sink = _Sink(stream)
            sink.write(os.urandom(size))
            sink.commit()
        except BaseException:
            stream.close()
            raise
        return stream

    def _channel(self, topic: str, schema: dict) -> int:
        schema_id = self._writer.register_schema(schema["title"], "jsonschema", json.dumps(schema).encode())
        channel_id = self._writer.register_channel(topic, "json", schema_id)
        self._schemas[topic] = (schema_id, channel_id, schema)
        return channel_id

    # -- what the server calls --------------------------------------------------------------------------------
    def put(self, rows: np.ndarray) -> None:
        """A block of signal rows (rows, channels); dropped and counted when the queue is full (or the writer
        has stopped)."""
        if self.error is None:
            try:
                self._queue.put_nowait(("rows", rows))
                return
            except queue.Full:
                pass
        self._drop(rows.shape[0])

    def event(self, topic: str, payload: dict) -> None:
        """One message on an event topic (/faults, /strides, /commands; /commands' value is made text)."""
        if topic not in self._events or topic == "/recorder":
            raise ValueError(f"recorder event topic {topic!r}; allowed: "
                             + ", ".join(t for t in self._events if t != "/recorder"))
        if topic == "/commands" and not isinstance(payload.get("value"), str | None):
            payload = payload | {"value": _value_text(payload["value"])}
        if self.error is None:
            try:
                self._queue.put_nowait((topic, payload))
                return
            except queue.Full:
                pass
        self._drop(1)

    def _drop(self, n: int) -> None:
        with self._counts:
            self.dropped += n

    # -- the writer thread --------------------------------------------------------------------------------------
    def _run(self) -> None:
        try:
            self._write()
        except Exception as error:  # the session goes on without its recording, and says so
            self._fail(error)

    def _write(self) -> None:
        last_flush = time.monotonic()
        while not (self._stop.is_set() and self._queue.empty()):
            try:
                item = self._queue.get(timeout=0.1)
            except queue.Empty:
                item = None
            if item is not None:
                self._take(*item)
            now = time.monotonic()
            if now - last_flush >= FLUSH_EVERY_S:
                self._flush()
                last_flush = now

    def fail(self, text: str) -> None:
        """Fault injection: the writer's next write fails as a full disk's would."""
        self._injected_failure = text

    def _take(self, kind: str, payload) -> None:
        if getattr(self, "_injected_failure", None):
            raise OSError(errno.ENOSPC, self._injected_failure)
        if kind == "rows":
            self._rows(payload)
            return
        time_s = payload.get("time_s")
        t_ns = self._epoch_ns(time_s) if isinstance(time_s, int | float) else time.time_ns()
        self._writer.add_message(self._events[kind], log_time=t_ns, data=json_text(payload).encode(),
                                 publish_time=t_ns)
        self.records += 1

    def _rows(self, block: np.ndarray) -> None:
        names, ints, start_col = self.signals.names, self._int_cols, self._start_col
        offset = self.clock_offset_ns
        for row in block.tolist():
            for i in ints:
                if row[i] == row[i]:  # not NaN: a NaN stays a float, written as null
                    row[i] = int(row[i])
            start = row[start_col] if start_col is not None else None
            t_ns = offset + round(start * 1e9) if isinstance(start, float) and math.isfinite(start) else time.time_ns()
            self._writer.add_message(self._signals, log_time=t_ns,
                                     data=json_text(dict(zip(names, row, strict=True))).encode(), publish_time=t_ns)
            self.records += 1
        if block.shape[0]:
            last = block[-1]
            if self._time_col is not None and start_col is not None:
                self._last_row = (float(last[self._time_col]), float(last[start_col]))
            if self._cycle_col is not None:
                self._last_cycle = int(last[self._cycle_col])

    def _epoch_ns(self, time_s: float) -> int:
        """The epoch time of session time ``time_s``, through the latest row's (time, start)."""
        if self._last_row is None or not math.isfinite(time_s):
            return time.time_ns()
        row_time, row_start = self._last_row
        return self.clock_offset_ns + round((row_start + (time_s - row_time)) * 1e9)

    def _session_time(self) -> float:
        return self._last_row[0] if self._last_row is not None else 0.0

    def _counts_payload(self, extra: int = 1, error: str | None = None) -> dict:
        return {"records": self.records + extra, "dropped": self.dropped, "overruns": self.overruns,
                "time_s": self._session_time(), "error": error}

    def _flush(self) -> None:
        t_ns = time.time_ns()
        self._writer.add_message(self._events["/recorder"], log_time=t_ns,
                                 data=json_text(self._counts_payload()).encode(), publish_time=t_ns)
        self.records += 1
        self._writer.flush()
        self._sink.commit()
        self.flushes += 1
        self.flushed_records = self.records

    # -- a failed write -----------------------------------------------------------------------------------------
    def _fail(self, error: BaseException) -> None:
        text = f"{type(error).__name__}: {error}"
        with self._counts:
            self.error = text
            # what the writer held since the last flush never reached the disk
            self.dropped += self.records - self.flushed_records
            self.records = self.flushed_records
        LOG.error("recording stopped: %s", text)
        if self.on_failure is not None:
            try:
                self.on_failure(text)
            except Exception:  # the host's trouble must not hide the recording's
                LOG.exception("the recorder's on_failure callback raised")
        self._drain()
        self._release_reserve()
        try:
            self._sink.cut(self._sink.committed, self._sink.crc)
            self._write_tail()
        except OSError as again:
            LOG.error("the recording's last records could not be written either: %s", again)
            self._tail = None
            with contextlib.suppress(OSError):  # what part of the tail went in would read as a corrupt record
                self._sink.cut(self._sink.committed, self._sink.crc)

    def _drain(self) -> None:
        while True:
            try:
                kind, payload = self._queue.get_nowait()
            except queue.Empty:
                return
            self._drop(payload.shape[0] if kind == "rows" else 1)

    def _tail_bytes(self) -> bytes:
        """The failure's last records after the last flush: the two topics' schemas and channels again (the first
        chunk may be what failed), RECORDING_FAILED, the true counts, the data section's end and a footer."""
        assert self.error is not None
        builder = RecordBuilder()
        for topic in ("/faults", "/recorder"):
            schema_id, channel_id, schema = self._schemas[topic]
            Schema(id=schema_id, name=schema["title"], encoding="jsonschema", data=json.dumps(schema).encode()
                   ).write(builder)
            Channel(id=channel_id, topic=topic, message_encoding="json", schema_id=schema_id, metadata={}
                    ).write(builder)
        time_s = self._session_time()
        t_ns = self._epoch_ns(time_s)
        fault = Fault("RECORDING_FAILED", time_s, self._last_cycle, self.error).to_dict()
        Message(channel_id=self._events["/faults"], log_time=t_ns, publish_time=t_ns, sequence=0,
                data=json_text(fault).encode()).write(builder)
        Message(channel_id=self._events["/recorder"], log_time=t_ns, publish_time=t_ns, sequence=0,
                data=json_text(self._counts_payload(2, self.error)).encode()).write(builder)
        records = builder.end()
        # no summary section (its chunk indexes are the broken writer's): readers stream the file
        end = RecordBuilder()
        DataEnd(data_section_crc=zlib.crc32(records, self._sink.crc)).write(end)
        Footer(summary_start=0, summary_offset_start=0, summary_crc=0).write(end)
        return records + end.end() + MCAP0_MAGIC

    def _write_tail(self) -> None:
        before = (self._sink.committed, self._sink.crc)
        data = self._tail_bytes()
        self._sink.write(data)
        self._sink.commit()
        self._tail = (*before, data)
        self.records += 2

    def _rewrite_tail(self) -> None:
        """The tail again with the counts at close (drops went on after the failure); the old one back if the new
        one does not fit."""
        offset, crc, old = self._tail
        self.records -= 2
        try:
            self._sink.cut(offset, crc)
            self._write_tail()
        except OSError as error:
            LOG.error("the recording's final counts could not be written: %s", error)
            with contextlib.suppress(OSError):
                self._sink.cut(offset, crc)
                self._sink.write(old)
                self._sink.commit()
                self.records += 2

    def _release_reserve(self) -> None:
        if self._reserve is not None:
            with contextlib.suppress(OSError):
                self._reserve.truncate(0)  # its room back at once, whoever else holds it open
            with contextlib.suppress(OSError):
                self._reserve.close()
            self._reserve = None

    def close(self) -> None:
        """Write what is queued, the counts, the summary and the footer; after a failure, the tail again with the
        final counts."""
        if self._closed:
            return
        self._stop.set()
        self._thread.join()
        try:
            if self.error is None:
                try:
                    while not self._queue.empty():  # what came while the writer thread was ending
                        self._take(*self._queue.get_nowait())
                    self._flush()
                    self._writer.finish()
                    self._sink.commit()
                except Exception as error:
                    self._fail(error)
            else:
                self._drain()
                if self._tail is not None:
                    self._rewrite_tail()
        finally:
            self._closed = True
            self._release_reserve()
            self._sink.stream.close()
