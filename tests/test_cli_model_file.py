"""`handbench check` on a ROS package layout and on a file with placeholder limits."""

from __future__ import annotations

from app.cli import main
from tests.core.hand_file_builders import placeholder_hand
from tests.core.test_model_file import ros_package


def test_check_reads_a_ros_package(tmp_path, capsys):
    urdf = ros_package(tmp_path)  # mypkg/package.xml, mypkg/urdf/hand.urdf, package://mypkg/meshes/x.stl
    assert main(["check", str(urdf)]) == 0
    out = capsys.readouterr().out
    assert "collision shapes: 4 (box, mesh)" in out


def test_check_refuses_a_mesh_leaving_the_package(tmp_path, capsys):
    urdf = ros_package(tmp_path, "package://mypkg/../../x.stl")
    assert main(["check", str(urdf)]) == 2
    assert "leaves the hand's folder" in capsys.readouterr().err


def test_check_prints_the_flags(tmp_path, capsys):
    urdf = tmp_path / "p.urdf"
    urdf.write_text(placeholder_hand(effort=100.0, inertia=1.0))
    assert main(["check", str(urdf)]) == 0
    out = capsys.readouterr().out
    assert "implausible values flagged: 3" in out
    assert "[effort] joint 'ja'" in out and "[effort] joint 'jb'" in out and "[inertia] link 'b'" in out
    assert "thumb: none found" in out
