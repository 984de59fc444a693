"""`cogait serve` and `cogait session` as a user runs them: the URL first on stdout, a recording that survives
SIGKILL up to its last flush, its summary and CSV export, and bad input refused with exit code 2."""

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

import pytest
from mcap.reader import make_reader

from cogait.cli.main import main
from cogait.runtime.session_file import read_recording

COGAIT = [sys.executable, "-m", "cogait.cli.main"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Served:
    """``cogait serve`` in its own process group (so that SIGKILL reaches the loop process too)."""

    def __init__(self, *args: str):
        self.port = free_port()
        self.process = subprocess.Popen([*COGAIT, "serve", "--device", "lokomat", "--port", str(self.port), *args],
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


def test_serve_prints_its_url_first_and_runs_the_loop():
    """The first stdout line is http://127.0.0.1:PORT/?token=TOKEN; /api/status answers with the loop running."""
    served = Served()
    try:
        assert served.url.startswith(f"http://127.0.0.1:{served.port}/?token=") and len(served.url) > 40
        status = served.call("/api/status")
        assert status["state"] == "stopped" and status["alive"]
        assert served.call("/api/command", {"cmd": "start"})["state"] == "running"
    finally:
        served.stop()
    assert served.process.returncode == 0


def test_a_killed_session_keeps_everything_up_to_its_last_flush(tmp_path):
    """SIGKILL to the server and the loop: the recording reads back, CRCs checked, at least every record the
    recorder had flushed when asked just before the kill."""
    served = Served("--record", str(tmp_path))
    try:
        served.call("/api/command", {"cmd": "start"})
        time.sleep(3.5)
        flushed = served.call("/api/status")["recording"]["flushed_records"]
        assert flushed > 1500
    finally:
        served.kill()
    (path,) = tmp_path.glob("*.mcap")
    recording = read_recording(path)
    assert not recording.complete and recording.records >= flushed
    cycles = [row[0] for row in recording.rows]
    assert cycles == list(range(int(cycles[0]), int(cycles[0]) + len(cycles)))  # none lost in between
    assert recording.metadata["version"] and json.loads(recording.metadata["config"])["patient"]


def test_session_summary_and_export(tmp_path):
    """A session stopped cleanly: the summary has the contract's keys (JSON), the export writes the CSV files."""
    served = Served("--record", str(tmp_path / "rec"))
    try:
        served.call("/api/command", {"cmd": "start"})
        time.sleep(1.5)
        served.call("/api/command", {"cmd": "estop"})
        time.sleep(0.3)
    finally:
        served.stop()
    (path,) = (tmp_path / "rec").glob("*.mcap")
    with open(path, "rb") as f:  # the mcap library's indexed reader (what viewers use): summary, schemas, messages
        reader = make_reader(f)
        summary_section = reader.get_summary()
        assert summary_section is not None and summary_section.statistics.message_count > 1000
        topics = {channel.topic for channel in summary_section.channels.values()}
        assert topics == {"/signals", "/faults", "/strides", "/recorder"}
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
    assert rows[0][:2] == ["cycle", "time"] and len(rows) == summary["cycles"] + 1
    assert "ESTOP" in (tmp_path / "csv" / "faults.csv").read_text()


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


