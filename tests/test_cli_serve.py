"""`cogait serve` and `cogait session` as a user runs them: the URL first on stdout, a recording that survives
SIGKILL up to its last flush, its summary and CSV export, Foxglove's reader opening both, and bad input refused
with exit code 2."""

from __future__ import annotations

import csv
import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
from loaded_host import TOLERANT_SERVER_TIMEOUT_S, TOLERANT_STALL_MS, TOLERANT_WATCHDOG_S
from mcap.reader import make_reader

from cogait.cli.main import main
from cogait.runtime.session_file import read_recording
from cogait.runtime.shared import STATES

COGAIT = [sys.executable, "-m", "cogait.cli.main"]
FOXGLOVE = Path(__file__).resolve().parent / "foxglove"  # Foxglove's MCAP reader, from the npm registry


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Served:
    """``cogait serve`` in its own process group (so that SIGKILL reaches the loop process too)."""

    def __init__(self, *args: str):
        self.port = free_port()
        # the e-stop listener on any free port; a loaded host's stall limit (tests/loaded_host.py)
        self.process = subprocess.Popen([*COGAIT, "serve", "--device", "lokomat", "--port", str(self.port),
                                         "--estop-port", "0", "--stall-ms", str(TOLERANT_STALL_MS),
                                         "--drive-watchdog-s", str(TOLERANT_WATCHDOG_S),
                                         "--server-timeout", str(TOLERANT_SERVER_TIMEOUT_S), *args],
                                        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                        start_new_session=True)
        self.url = self.process.stdout.readline().strip()

    def call(self, path: str, body: dict | None = None) -> dict:
        token = self.url.split("token=")[1]
        data = None if body is None else json.dumps(body).encode()
        request = urllib.request.Request(f"http://127.0.0.1:{self.port}{path}?token={token}", data=data)
        with urllib.request.urlopen(request, timeout=10) as response:
            return json.loads(response.read())

    def kill(self) -> None:
        os.killpg(self.process.pid, signal.SIGKILL)
        self.process.wait(10)

    def stop(self) -> None:
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(20)
            except subprocess.TimeoutExpired:
                self.kill()


def _first_frames(served: Served) -> tuple[str | None, dict, dict]:
    """A WebSocket client that offers permessage-deflate, as browsers do: the extensions the server took, the
    stream's header and its first frame."""
    from websockets.sync.client import connect

    token = served.url.split("token=")[1]
    with connect(f"ws://127.0.0.1:{served.port}/ws?token={token}", open_timeout=10) as ws:
        return ws.response.headers.get("Sec-WebSocket-Extensions"), json.loads(ws.recv(10)), json.loads(ws.recv(10))


def test_serve_prints_its_url_first_and_runs_the_loop():
    """The first stdout line is http://127.0.0.1:PORT/?token=TOKEN; /api/status answers with the loop running;
    the WebSocket streams uncompressed frames (a frame compressed once per client was the server's largest cost)."""
    served = Served()
    try:
        assert served.url.startswith(f"http://127.0.0.1:{served.port}/?token=") and len(served.url) > 40
        status = served.call("/api/status")
        assert status["state"] == "stopped" and status["alive"]
        assert served.call("/api/command", {"cmd": "start"})["state"] == "running"
        extensions, head, frame = _first_frames(served)
        assert extensions is None and "channels" in head and "rows" in frame
    finally:
        served.stop()
    assert served.process.returncode == 0


@pytest.fixture(scope="module")
def killed_recording(tmp_path_factory):
    """A session SIGKILLed (server and loop) 3.5 s into a walk: its recording, and the records the recorder said
    it had flushed just before the kill."""
    folder = tmp_path_factory.mktemp("killed")
    served = Served("--record", str(folder))
    try:
        served.call("/api/command", {"cmd": "start"})
        time.sleep(3.5)
        flushed = served.call("/api/status")["recording"]["flushed_records"]
    finally:
        served.kill()
    (path,) = folder.glob("*.mcap")
    return path, flushed


@pytest.fixture(scope="module")
def stopped_recording(tmp_path_factory):
    """A session that walked 1.5 s, was e-stopped and ended cleanly (SIGINT): its recording."""
    folder = tmp_path_factory.mktemp("stopped")
    served = Served("--record", str(folder))
    try:
        served.call("/api/command", {"cmd": "start"})
        time.sleep(1.5)
        served.call("/api/command", {"cmd": "estop"})
        time.sleep(0.3)
    finally:
        served.stop()
    (path,) = folder.glob("*.mcap")
    return path


def test_a_killed_session_keeps_everything_up_to_its_last_flush(killed_recording):
    """SIGKILL to the server and the loop: the recording reads back, CRCs checked, at least every record the
    recorder had flushed when asked just before the kill."""
    path, flushed = killed_recording
    assert flushed > 1500
    recording = read_recording(path)
    assert not recording.complete and recording.records >= flushed
    cycles = [row[0] for row in recording.rows]
    assert cycles == list(range(int(cycles[0]), int(cycles[0]) + len(cycles)))  # none lost in between
    assert recording.metadata["version"] and json.loads(recording.metadata["config"])["patient"]


def test_session_summary_and_export(stopped_recording, tmp_path):
    """A session stopped cleanly: the summary has the contract's keys (JSON), the export writes the CSV files."""
    path = stopped_recording
    with open(path, "rb") as f:  # the mcap library's indexed reader (what viewers use): summary, schemas, messages
        reader = make_reader(f)
        summary_section = reader.get_summary()
        assert summary_section is not None and summary_section.statistics.message_count > 1000
        topics = {channel.topic for channel in summary_section.channels.values()}
        assert topics == {"/signals", "/faults", "/strides", "/commands", "/recorder"}
        assert all(schema.encoding == "jsonschema" for schema in summary_section.schemas.values())
    out = tmp_path / "s.json"
    assert main(["session", "summary", str(path), "--json", str(out)]) == 0
    summary = json.loads(out.read_text())
    assert {"duration_s", "cycles", "records", "dropped", "faults", "overruns"} <= set(summary)
    assert summary["complete"] and summary["cycles"] > 1000 and summary["duration_s"] > 1.0
    assert [f["code"] for f in summary["faults"]] == ["ESTOP"]
    assert main(["session", "export", str(path), "--csv", str(tmp_path / "csv")]) == 0
    with open(tmp_path / "csv" / "signals.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0][:4] == ["cycle", "time [s]", "state", "stride"] and len(rows) == summary["cycles"] + 1
    assert {"running", "estop"} <= {row[2] for row in rows[1:]} <= set(STATES)  # the state by name
    assert rows[1][0].isdigit() and rows[1][3].isdigit()  # counts as integers, not 12.0
    assert "ESTOP" in (tmp_path / "csv" / "faults.csv").read_text()


def test_foxglove_opens_a_finished_recording(stopped_recording):
    """Foxglove's reader (@mcap/core, zstd, CRCs) opens a finished recording by its index, every channel's JSON
    Schema is one Foxglove builds fields from, and it reads every record the Python reader reads."""
    opened = foxglove_read(stopped_recording)
    recording = read_recording(stopped_recording)
    assert opened["reader"] == "indexed" and opened["metadata"] == ["cogait"]
    assert set(opened["channels"]) == {"/signals", "/faults", "/strides", "/commands", "/recorder"}
    assert opened["counts"]["/signals"] == len(recording.rows) > 1000
    assert opened["counts"]["/faults"] == len(recording.faults) == 1
    assert sum(opened["counts"].values()) == recording.records
    for topic, channel in opened["channels"].items():
        assert (channel["messageEncoding"], channel["schemaEncoding"]) == ("json", "jsonschema"), topic
        assert foxglove_schema_problems(channel["schema"]) == [], topic
        for message in opened["messages"].get(topic, []):
            assert message_problems(message, channel["schema"]) == [], topic
    assert opened["messages"]["/faults"][0]["code"] == "ESTOP"


def test_foxglove_streams_a_recording_whose_disk_filled(tmp_path, monkeypatch):
    """Foxglove streams a disk-full recording to its footer: every record, each as its schema declares."""
    from test_recorder import fill_the_disk

    rec, _, _ = fill_the_disk(tmp_path, monkeypatch)
    opened = foxglove_read(rec.path)
    recording = read_recording(rec.path)
    assert opened["reader"] == "stream" and recording.end == "recording_failed"
    assert sum(opened["counts"].values()) == recording.records == rec.records
    assert opened["messages"]["/faults"][-1]["code"] == "RECORDING_FAILED"
    assert opened["messages"]["/recorder"][-1]["dropped"] == rec.dropped
    assert opened["messages"]["/commands"][0]["cmd"] == "start"
    for topic, channel in opened["channels"].items():
        assert foxglove_schema_problems(channel["schema"]) == [], topic
        for message in opened["messages"].get(topic, []):
            assert message_problems(message, channel["schema"]) == [], topic


def test_the_recording_keeps_the_wall_clock(stopped_recording):
    """A served session's log times are epoch ns of now: each row's start plus the metadata's clock offset."""
    recording = read_recording(stopped_recording)
    offset = int(recording.metadata["clock_offset_ns"])
    start = recording.channels.index("start")
    with open(stopped_recording, "rb") as f:
        signals = [(message.log_time, json.loads(message.data)) for _, channel, message
                   in make_reader(f).iter_messages(topics=["/signals"])]
    assert abs(signals[-1][0] - time.time_ns()) < 60e9
    assert all(log == offset + round(row["start"] * 1e9) for log, row in signals[:100])
    assert signals[0][1]["start"] == recording.rows[0][start]


def test_foxglove_streams_a_killed_recording(killed_recording):
    """A killed recording has no index: Foxglove's stream reader reads it from the start, CRCs checked, at least
    every record flushed before the kill, as the Python reader does."""
    path, flushed = killed_recording
    opened = foxglove_read(path)
    assert opened["reader"] == "stream"
    assert sum(opened["counts"].values()) == read_recording(path).records >= flushed


def foxglove_read(path) -> dict:
    """What tests/foxglove/read_mcap.mjs (Foxglove's MCAP reader under node) found in the recording at ``path``."""
    if not (FOXGLOVE / "node_modules").is_dir():
        pytest.fail(f"{FOXGLOVE}/node_modules is missing: `make setup` (or `make test`) installs Foxglove's reader")
    out = subprocess.run(["node", str(FOXGLOVE / "read_mcap.mjs"), str(path)], capture_output=True, text=True,
                         check=True, timeout=60)
    return json.loads(out.stdout)


# the JSON types Foxglove makes a field of (its JSON Schema reader, packages/mcap-support: parseJsonSchema)
_FIELD_TYPES = {"boolean", "string", "number", "integer", "object", "array"}
_ITEM_TYPES = {"boolean", "string", "number", "integer", "object"}


def foxglove_schema_problems(schema: dict, path: str = "") -> list[str]:
    """Why Foxglove would refuse a JSON Schema for a json channel: it takes an object with its properties, each of
    one type it knows (arrays of one such item type), strings plain or base64, and recurses into objects."""
    if schema.get("type") != "object" or not isinstance(schema.get("properties"), dict):
        return [f"{path or 'root'}: an object with properties"]
    problems = []
    for name, field in schema["properties"].items():
        where = f"{path}.{name}" if path else name
        kind = field.get("type")
        if not isinstance(kind, str) or kind not in _FIELD_TYPES:
            problems.append(f"{where}: type {kind!r}")
        elif kind == "object":
            problems += foxglove_schema_problems(field, where)
        elif kind == "array":
            item = field.get("items", {})
            if not isinstance(item.get("type"), str) or item["type"] not in _ITEM_TYPES:
                problems.append(f"{where}: items of type {item.get('type')!r}")
            elif item["type"] == "object":
                problems += foxglove_schema_problems(item, where)
        elif kind == "string" and field.get("contentEncoding") not in (None, "base64"):
            problems.append(f"{where}: contentEncoding {field['contentEncoding']!r}")
    return problems


_PYTHON_TYPES = {"number": (int, float), "integer": (int,), "string": (str,), "boolean": (bool,),
                 "array": (list,), "object": (dict,)}


def message_problems(message: dict, schema: dict) -> list[str]:
    """The message's fields that its schema does not declare, or declares with another type (null is a value
    left out)."""
    properties = schema["properties"]
    return [name for name, value in message.items() if name not in properties or (
        value is not None and not isinstance(value, _PYTHON_TYPES[properties[name]["type"]]))]


@pytest.mark.parametrize("argv", [
    ["serve", "--port", "70000"],
    ["serve", "--rate-hz", "0"],
    ["serve", "--device", "exoskeleton"],
    ["session", "summary", "no-such-file.mcap"],
])
def test_bad_input_exits_2_with_one_line(argv, capsys):
    """A bad port, rate, device or file: exit code 2 and one line naming it; nothing started."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("cogait: error")


def test_a_file_that_is_not_a_recording_is_refused(tmp_path, capsys):
    """`session summary` on a file that is not MCAP: exit 2, one line."""
    bogus = tmp_path / "x.mcap"
    bogus.write_bytes(b"not an mcap file at all")
    assert main(["session", "summary", str(bogus)]) == 2
    assert "MCAP" in capsys.readouterr().err


def test_a_port_in_use_is_refused(capsys):
    """A port another program holds: exit 2 naming --port, before the loop starts."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        assert main(["serve", "--port", str(port)]) == 2
    assert "--port" in capsys.readouterr().err


def test_recording_into_a_file_path_is_refused(tmp_path, capsys):
    """--record pointing at a file: exit 2, nothing written."""
    target = tmp_path / "file"
    target.write_text("x")
    assert main(["serve", "--record", str(target)]) == 2
    assert target.read_text() == "x" and "--record" in capsys.readouterr().err


