"""The session recorder and its reader, on real recordings made by the Recorder for a tiny fake device: a flipped
byte or a cut reads back what precedes it and says which, a full disk leaves a file that tells the truth, files
never overwrite one another, times are the wall clock's, commands are recorded, and the CSV export is typed and
unit-labelled."""

from __future__ import annotations

import csv
import dataclasses
import errno
import json
import os
import time

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader

from cogait.cli.main import main
from cogait.layout import Layout
from cogait.runtime import recorder as recorder_module
from cogait.runtime.recorder import Recorder, command_payload
from cogait.runtime.session_file import export_csv, read_recording, summary
from cogait.runtime.shared import STATES, signal_layout

SIGNALS = signal_layout(Layout("fake", [("x_angle", "rad"), ("x_torque", "N m")]))
STRIDE_PARAMS = [("a1", "1"), ("d1", "rad")]
#: a chunk record's fields before its compressed data: opcode, length, times, sizes, CRC, "zstd", data length
CHUNK_DATA_AT = 9 + 8 + 8 + 8 + 4 + 4 + 4 + 8


def rows(first: int, n: int, start_s: float | None = None) -> np.ndarray:
    """``n`` signal rows from cycle ``first`` at 1 kHz, walking (state 2), started on the monotonic clock."""
    start_s = time.perf_counter() if start_s is None else start_s
    out = np.zeros((n, len(SIGNALS.names)))
    k = np.arange(first, first + n)
    out[:, SIGNALS.names.index("cycle")] = k
    out[:, SIGNALS.names.index("time")] = k * 1e-3
    out[:, SIGNALS.names.index("state")] = STATES.index("running")
    out[:, SIGNALS.names.index("stride")] = k // 1000
    out[:, SIGNALS.names.index("start")] = start_s + (k - first) * 1e-3
    out[:, SIGNALS.names.index("x_angle")] = np.sin(k * 1e-3)
    return out


def record(folder, n: int = 12000, **kwargs) -> Recorder:
    """A closed recording of ``n`` rows (several chunks), one stride and one fault."""
    rec = Recorder(folder, SIGNALS, {"strides": 3}, 5, stride_params=STRIDE_PARAMS, **kwargs)
    for first in range(0, n, 500):
        rec.put(rows(first, 500))
    rec.event("/strides", {"stride": 1, "duration_s": 1.0, "params": [1.05, -0.07], "error": None, "time_s": 1.0})
    rec.event("/faults", {"code": "ESTOP", "time_s": 2.0, "cycle": 2000, "detail": "api", "priority": "high",
                          "action": "safe state"})
    rec.close()
    return rec


@pytest.fixture(scope="module")
def intact(tmp_path_factory):
    """A finished recording, its bytes, what it reads as, its chunks' offsets and the /signals messages in each."""
    rec = record(tmp_path_factory.mktemp("intact"))
    data = rec.path.read_bytes()
    with open(rec.path, "rb") as f:
        chunks = sorted(c.chunk_start_offset for c in make_reader(f).get_summary().chunk_indexes)
    with open(rec.path, "rb") as f:  # the signal rows each chunk holds, from mcap's own reader
        per_chunk, topics = [], {}
        for item in StreamReader(f, emit_chunks=True).records:
            if type(item).__name__ == "Chunk":
                from mcap.stream_reader import breakup_chunk

                inner = breakup_chunk(item)
                topics |= {r.id: r.topic for r in inner if type(r).__name__ == "Channel"}
                per_chunk.append(sum(type(r).__name__ == "Message" and topics[r.channel_id] == "/signals"
                                     for r in inner))
    assert len(chunks) >= 4
    return data, read_recording(rec.path), chunks, per_chunk


def test_a_flipped_byte_mid_file_is_corrupt_at_its_record(intact, tmp_path, capsys):
    """A byte flipped in chunk 3: 'corrupt at byte <its offset>', the rows of chunks 1-2 read back exactly."""
    data, whole, chunks, per_chunk = intact
    broken = bytearray(data)
    at = chunks[2] + CHUNK_DATA_AT + (chunks[3] - chunks[2]) // 4
    broken[at] ^= 0x40
    path = tmp_path / "flipped.mcap"
    path.write_bytes(bytes(broken))
    recording = read_recording(path)
    kept = sum(per_chunk[:2])
    assert (recording.end, recording.end_byte) == ("corrupt", chunks[2])
    assert recording.rows == whole.rows[:kept] and kept > 0
    assert main(["session", "summary", str(path)]) == 0
    assert f"corrupt at byte {chunks[2]}" in capsys.readouterr().out
    assert main(["session", "export", str(path), "--csv", str(tmp_path / "csv")]) == 0
    assert f"corrupt at byte {chunks[2]}" in capsys.readouterr().err
    with open(tmp_path / "csv" / "signals.csv") as f:
        assert len(list(csv.reader(f))) == kept + 1


def test_a_cut_file_is_cut_short_at_its_last_whole_record(intact, tmp_path, capsys):
    """A file cut inside chunk 3: 'cut short at byte <its offset>', the rows of chunks 1-2 read back exactly."""
    data, whole, chunks, per_chunk = intact
    path = tmp_path / "cut.mcap"
    path.write_bytes(data[:chunks[2] + 100])
    recording = read_recording(path)
    assert (recording.end, recording.end_byte) == ("cut_short", chunks[2])
    assert recording.rows == whole.rows[:sum(per_chunk[:2])]
    assert main(["session", "summary", str(path)]) == 0
    assert f"cut short at byte {chunks[2]}" in capsys.readouterr().out


@pytest.mark.parametrize("command", [["summary"], ["export", "--csv", "OUT"]])
def test_a_file_with_nothing_readable_is_refused_in_one_line(intact, tmp_path, capsys, command):
    """The first chunk's zstd frame broken, so no row can be read: exit 2 and one line, no traceback."""
    data, _, chunks, _ = intact
    broken = bytearray(data)
    broken[chunks[0] + CHUNK_DATA_AT] ^= 0xFF
    path = tmp_path / "broken.mcap"
    path.write_bytes(bytes(broken))
    argv = ["session", command[0], str(path)] + [str(tmp_path / a) if a == "OUT" else a for a in command[1:]]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("cogait: error: FILE") and f"byte {chunks[0]}" in err[0]


class Disk:
    """A disk whose room (``free`` bytes) the files it opens share: a write takes what fits, the next one raises
    ENOSPC; a truncation gives the room back (as deleting a file does)."""

    def __init__(self, free: int):
        self.free = free

    def open(self, path):
        return _DiskFile(self, open(path, "xb", buffering=0))


class _DiskFile:
    def __init__(self, disk: Disk, raw):
        self.disk, self.raw = disk, raw

    def write(self, data) -> int:
        if self.disk.free <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        written = self.raw.write(bytes(data[:self.disk.free]))
        self.disk.free -= written
        return written

    def truncate(self, size: int) -> None:
        self.disk.free += max(0, os.fstat(self.raw.fileno()).st_size - size)
        self.raw.truncate(size)

    def seek(self, offset: int) -> int:
        return self.raw.seek(offset)

    def fileno(self) -> int:
        return self.raw.fileno()

    def close(self) -> None:
        self.raw.close()


def wait_for(condition, timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.01)


def fill_the_disk(folder, monkeypatch, greedy: bool = False) -> tuple:
    """A recording whose disk fills after a command and 3000 rows are flushed, while 20000 more come; 2000 come
    after the failure; ``greedy``: another program takes every byte freed from then on. (the recorder, its
    on_failure calls, the rows put)"""
    monkeypatch.setattr(recorder_module, "FLUSH_EVERY_S", 0.05)
    disk = Disk(10**9)
    failures: list[str] = []

    def on_failure(text: str) -> None:
        failures.append(text)
        if greedy:
            disk.free = -10**9

    rec = Recorder(folder, SIGNALS, {"strides": 3}, 5, stride_params=STRIDE_PARAMS, opener=disk.open,
                   on_failure=on_failure)
    rec.event("/commands", command_payload(0.0, "start", "accepted", "operator"))
    rec.put(rows(0, 3000))
    wait_for(lambda: rec.flushed_records >= 3002)  # the command, the rows and a count
    disk.free = 20_000  # another program took the rest
    for first in range(3000, 23000, 500):
        rec.put(rows(first, 500))
    wait_for(lambda: rec.error is not None)
    for first in range(23000, 25000, 500):
        rec.put(rows(first, 500))
    rec.overruns = 7
    rec.close()
    return rec, failures, 25000


def test_a_full_disk_leaves_a_file_that_tells_the_truth(tmp_path, monkeypatch, capsys):
    """A disk filled mid-session: on_failure once, RECORDING_FAILED, a footer, every count as in memory."""
    rec, failures, put = fill_the_disk(tmp_path, monkeypatch)
    assert len(failures) == 1 and "No space left on device" in failures[0] and rec.error == failures[0]
    recording = read_recording(rec.path)
    assert recording.complete and recording.end == "recording_failed"
    counts = recording.counts
    assert (counts["records"], counts["dropped"], counts["overruns"]) == (rec.records, rec.dropped, 7)
    assert recording.records == rec.records
    cycles = [row[0] for row in recording.rows]
    assert cycles == list(range(len(cycles))) and len(cycles) >= 3000
    assert rec.dropped >= put - len(cycles) > 2000
    (fault,) = recording.faults
    assert (fault["code"], fault["priority"]) == ("RECORDING_FAILED", "medium")
    assert fault["action"] == "a controlled stop (compliant hold, then brake), not latched"
    assert counts["error"] == rec.error and recording.rows[-1][1] <= counts["time_s"] <= put * 1e-3
    out = tmp_path / "s.json"
    assert main(["session", "summary", str(rec.path), "--json", str(out)]) == 0
    assert f"recording failed at {counts['time_s']:.3f} s: {rec.error}" in capsys.readouterr().out
    assert json.loads(out.read_text())["recording_failed"] == {"time_s": counts["time_s"], "error": rec.error}


def test_no_room_even_for_the_tail_leaves_the_last_flush(tmp_path, monkeypatch):
    """No room even for the failure's tail: the file stays as its last flush left it, all of it readable."""
    rec, failures, _ = fill_the_disk(tmp_path, monkeypatch, greedy=True)
    recording = read_recording(rec.path)
    assert len(failures) == 1 and recording.end == "cut_short" and not recording.complete
    assert recording.records == rec.flushed_records >= 3001
    assert [row[0] for row in recording.rows] == list(range(len(recording.rows)))


def test_sessions_started_in_the_same_second_get_their_own_files(tmp_path, monkeypatch):
    """Two sessions in the same second beside an older file of that name: three files, none overwritten."""
    monkeypatch.setattr(recorder_module, "session_stem", lambda: "session-20250101-120000")
    (tmp_path / "session-20250101-120000.mcap").write_bytes(b"someone else's")
    first = Recorder(tmp_path, SIGNALS, {}, 0)
    second = Recorder(tmp_path, SIGNALS, {}, 0)
    first.put(rows(0, 10))
    second.put(rows(100, 20))
    first.close()
    second.close()
    assert [p.name for p in (first.path, second.path)] == ["session-20250101-120000-2.mcap",
                                                             "session-20250101-120000-3.mcap"]
    assert (tmp_path / "session-20250101-120000.mcap").read_bytes() == b"someone else's"
    assert [r[0] for r in read_recording(first.path).rows] == list(range(10))
    assert [r[0] for r in read_recording(second.path).rows] == list(range(100, 120))
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(  # no reserve file left behind
        ["session-20250101-120000.mcap", first.path.name, second.path.name])


def test_log_times_are_the_wall_clock_of_each_cycle(tmp_path):
    """log_time is epoch ns: a row's start + the metadata's offset; an event's time_s through the last row."""
    rec = Recorder(tmp_path, SIGNALS, {}, 0)
    block = rows(0, 100)
    rec.put(block)
    rec.event("/faults", {"code": "ESTOP", "time_s": 0.25, "cycle": 250, "detail": "", "priority": "high",
                          "action": ""})
    rec.close()
    with open(rec.path, "rb") as f:
        reader = make_reader(f)
        offset = int(next(reader.iter_metadata()).metadata["clock_offset_ns"])
        times = {}
        for _, channel, message in reader.iter_messages():
            times.setdefault(channel.topic, []).append((message.log_time, message.publish_time))
    start = block[:, SIGNALS.names.index("start")]
    assert [t for t, _ in times["/signals"]] == [offset + round(s * 1e9) for s in start]
    last_time, last_start = block[-1, 1], start[-1]
    assert times["/faults"][0][0] == offset + round((last_start + 0.25 - last_time) * 1e9)
    assert all(log == publish for topic in times.values() for log, publish in topic)
    assert abs(times["/signals"][0][0] - time.time_ns()) < 60e9


def test_commands_are_recorded_and_exported(tmp_path):
    """Commands read back from /commands (every field typed), are counted and exported to commands.csv."""
    rec = Recorder(tmp_path, SIGNALS, {}, 0)
    rec.event("/commands", command_payload(1.5, "set", "accepted", "operator", "adaptation.w", 0.25))
    rec.event("/commands", command_payload(2.0, "adaptation", "accepted", "observer", value=False))
    rec.event("/commands", {"time_s": 2.5, "cmd": "start", "key": None, "value": None,
                            "outcome": "409 start: refused in state 'estop'", "source": "operator"})
    rec.event("/commands", command_payload(3.0, "estop", "accepted", "estop-listener"))
    with pytest.raises(ValueError, match="/nonsense"):
        rec.event("/nonsense", {})
    rec.close()
    recording = read_recording(rec.path)
    assert [c["value"] for c in recording.commands] == ["0.25", "false", None, None]
    assert summary(recording)["commands"] == 4
    properties = recording.schemas["/commands"]["properties"]
    assert set(properties) == {"time_s", "cmd", "key", "value", "outcome", "source"}
    assert all(isinstance(p["type"], str) for p in properties.values())
    export_csv(recording, tmp_path / "csv")
    with open(tmp_path / "csv" / "commands.csv") as f:
        table = list(csv.reader(f))
    assert table[0] == ["time_s [s]", "cmd", "key", "value", "outcome", "source"]
    assert table[1] == ["1.5", "set", "adaptation.w", "0.25", "accepted", "operator"]
    assert table[3] == ["2.5", "start", "", "", "409 start: refused in state 'estop'", "operator"]


def test_the_csv_export_is_typed_and_labelled(intact, tmp_path):
    """CSV headers carry units, the state is named, counts are integers, a stride's d is a column in deg."""
    _, recording, _, _ = intact
    export_csv(recording, tmp_path)
    with open(tmp_path / "signals.csv") as f:
        signals = list(csv.reader(f))
    assert signals[0][:4] == ["cycle", "time [s]", "state", "stride"]
    assert signals[0][-2:] == ["x_angle [rad]", "x_torque [N m]"]
    assert signals[1001][:4] == ["1000", "1.0", "running", "1"]
    with open(tmp_path / "faults.csv") as f:
        faults = list(csv.DictReader(f))
    assert faults[0]["cycle"] == "2000" and faults[0]["time_s [s]"] == "2.0"
    with open(tmp_path / "strides.csv") as f:
        strides = list(csv.DictReader(f))
    assert list(strides[0]) == ["stride", "duration_s [s]", "a1", "d1 [deg]", "error", "time_s [s]"]
    assert strides[0]["stride"] == "1" and float(strides[0]["a1"]) == 1.05
    assert float(strides[0]["d1 [deg]"]) == pytest.approx(np.degrees(-0.07), rel=1e-12)


def _scenario():
    from cogait.adaptation.jezernik2004.parameterisation import TrajectoryParams
    from cogait.devices.lokomat.config import LokomatConfig, default_adaptation
    from cogait.patient.virtual_patient import VirtualPatient

    patient = VirtualPatient(desired=TrajectoryParams.from_degrees(a1=1.05, d1=-4.0))
    return LokomatConfig(algorithm="direct", controller="position", strides=2, seed=7, patient=patient,
                         adaptation=dataclasses.replace(default_adaptation("direct"), extent_w=0.2))


@pytest.mark.parametrize("named", [True, False], ids=["controller-named", "controller-paired"])
def test_the_summary_gives_back_the_scenario_to_run_again(tmp_path, named):
    """summary --json's config and S.toml give back the recorded scenario, and lokomat simulate runs it."""
    from cogait.cli.scenario import lokomat_config, read_toml
    from cogait.mapping import to_mapping

    config = _scenario() if named else dataclasses.replace(_scenario(), controller=None, adaptation=None)
    rec = Recorder(tmp_path, SIGNALS, to_mapping(config), config.seed)
    rec.close()
    out = tmp_path / "s.json"
    assert main(["session", "summary", str(rec.path), "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["seed"] == 7 and isinstance(result["seed"], int)
    for back in (lokomat_config(result["config"]), lokomat_config(read_toml(tmp_path / "s.toml"))):
        assert back == config if named else back.to_mapping() == config.to_mapping()
    assert result["config"]["controller"] == "position"
    assert main(["lokomat", "simulate", "--config", str(tmp_path / "s.toml"), "--json", str(tmp_path / "r.json")]) \
        == 0
    assert json.loads((tmp_path / "r.json").read_text())["strides"] == 2
