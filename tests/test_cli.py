"""The `handbench` command as a user runs it: the library listing and `check` on real URDF files."""

from __future__ import annotations

import subprocess
import sys

import pytest

from app.cli import main
from app.core.library import list_hands
from tests.conftest import public_hand


def test_hands_lists_the_library(capsys):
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
