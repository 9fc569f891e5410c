"""The `handbench` command as a user runs it: the library listing and `check` on real URDF files."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from app.cli import main
from app.core.library import list_hands
from tests.conftest import public_hand


def test_hands_lists_the_library(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("HANDBENCH_DATA_DIR", str(tmp_path))  # no uploads: the command lists them after the library
    assert main(["hands"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == len(list_hands()) == 5
    assert {line.split()[0] for line in out} == {"tri8", "quad4", "tri9", "linkage3", "dhmn5"}


@pytest.mark.parametrize(
    ("folder", "urdf", "fingers"),
    [("allegro_right", "allegro_hand_right.urdf", 4), ("leap_right", "leap_hand_right.urdf", 4)],
)
def test_check_summarises_a_public_hand(capsys, folder, urdf, fingers):
    assert main(["check", str(public_hand(folder, urdf))]) == 0
    out = capsys.readouterr().out
    assert "16 movable, 16 actuated, 0 coupled" in out
    assert f"fingers: {fingers}" in out
    assert out.count("actuated ") == 16


def test_check_shows_couplings_and_unknown_limits(tmp_path, capsys):
    urdf = tmp_path / "h.urdf"
    urdf.write_text(
        '<robot name="h"><link name="p"/><link name="a"/><link name="b"/>'
        '<joint name="j1" type="revolute"><parent link="p"/><child link="a"/><axis xyz="1 0 0"/>'
        '<limit lower="0" upper="1" effort="0" velocity="1"/></joint>'
        '<joint name="j2" type="revolute"><parent link="a"/><child link="b"/><axis xyz="1 0 0"/>'
        '<limit lower="0" upper="1" effort="1" velocity="1"/><mimic joint="j1" multiplier="0.5"/></joint></robot>'
    )
    assert main(["check", str(urdf)]) == 0
    out = capsys.readouterr().out
    assert "= 0.5 * j1 + 0" in out and "unknown" in out and "torque limit unknown" in out


def test_check_reports_a_bad_file_and_exits_2(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot><link name='a'>")
    run = subprocess.run([sys.executable, "-m", "app.cli", "check", str(bad)], capture_output=True, text=True)
    assert run.returncode == 2
    assert "not well-formed" in run.stderr


def test_serve_with_two_workers_shares_one_port_and_plans(tmp_path):
    """`handbench serve --workers 2`: a supervisor and two server processes on one port; an upload is then
    found on every fresh connection, whichever worker takes it (they share the data folder)."""
    import json
    import os
    import socket
    import time
    import urllib.request

    from tests.api.conftest import gripper_urdf

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = os.environ | {"HANDBENCH_DATA_DIR": str(tmp_path)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--workers", "2"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    base = f"http://127.0.0.1:{port}/api/v1"

    def children() -> set[int]:
        kids = set()
        for stat in os.listdir("/proc"):
            if stat.isdigit():
                try:
                    fields = Path(f"/proc/{stat}/stat").read_text().rsplit(")", 1)[1].split()
                except OSError:
                    continue
                if int(fields[1]) == proc.pid:
                    kids.add(int(stat))
        return kids

    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                with urllib.request.urlopen(base + "/health", timeout=2) as r:
                    assert json.load(r)["status"] == "ok"
                if len(children()) >= 2:
                    break
            except OSError:
                pass
            assert proc.poll() is None, proc.stderr.read()
            assert time.monotonic() < deadline, "the two workers never came up"
            time.sleep(0.3)
        assert len(children()) >= 2, "two worker processes under the supervisor"
        boundary = "handbench-test"
        body = (
            f'--{boundary}\r\nContent-Disposition: form-data; name="file"; filename="g.urdf"\r\n'
            f"Content-Type: application/xml\r\n\r\n{gripper_urdf('Two Workers')}\r\n--{boundary}--\r\n"
        ).encode()
        up = urllib.request.Request(
            base + "/hands",
            data=body,
            method="POST",
            headers={"Content-Type": f"multipart/form-data; boundary={boundary}"},
        )
        with urllib.request.urlopen(up, timeout=10) as r:
            assert r.status == 201
        for _ in range(6):  # fresh connections, spread over the workers by the kernel
            with urllib.request.urlopen(base + "/hands/two-workers", timeout=10) as r:
                assert json.load(r)["id"] == "two-workers"
    finally:
        proc.terminate()
        proc.wait(timeout=20)


def test_serve_refuses_zero_workers():
    run = subprocess.run([sys.executable, "-m", "app.cli", "serve", "--workers", "0"], capture_output=True, text=True)
    assert run.returncode == 2 and "--workers must be at least 1" in run.stderr


def test_serve_prints_the_one_url_to_open_last_and_never_viser_s_own_port():
    """`handbench serve`: the last URL on the terminal is the public port's workbench, and it answers; viser's
    internal loopback port (its banner) appears nowhere in the output."""
    import re
    import socket
    import time
    import urllib.request

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve", "--port", str(port)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    lines: list[str] = []
    try:
        deadline = time.monotonic() + 90
        assert proc.stdout is not None
        while not any("handbench is ready" in line for line in lines):
            line = proc.stdout.readline()
            assert line or proc.poll() is None, "".join(lines)
            lines.append(line)
            assert time.monotonic() < deadline, "no ready line: " + "".join(lines)
        lines.append(proc.stdout.readline())  # the ready message's second line
        urls = re.findall(r"(?:https?|wss?)://[^\s)]+", "".join(lines))
        ports = {int(p) for p in re.findall(r"://[^/\s:]+:(\d+)", "".join(lines))}
        assert ports == {port}, f"only the public port is shown, got {ports}: {''.join(lines)}"
        ready = next(line for line in lines if "handbench is ready" in line)
        opened = re.search(r"open (\S+)", ready)
        assert opened is not None and opened.group(1) == f"http://127.0.0.1:{port}/workbench/"
        assert urls.index(opened.group(1)) >= len(urls) - 3, "the URL to open comes last (its line, then a hint)"
        with urllib.request.urlopen(opened.group(1), timeout=10) as r:
            assert r.status == 200 and b"<html" in r.read().lower()
    finally:
        proc.terminate()
        proc.wait(timeout=20)
