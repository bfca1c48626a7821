"""URDF robots through the robot-file and scenario paths: the Panda preset, robot TOML
files that point at a URDF, and their errors in the command-line tools (exit 2, one line)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from importlib import resources

import numpy as np
import pytest

import nsctrl
from nsctrl.spec import ConfigError, load_robot, preset_robot
from nsctrl.spec import URDFRobotSpec

PANDA_URDF = resources.files("nsctrl") / "robots" / "panda.urdf"
PAPER = (resources.files("nsctrl") / "scenarios" / "paper.toml").read_text(encoding="utf-8")


def test_panda_preset_is_the_urdf_with_the_flange_as_tip():
    spec = preset_robot("panda")
    assert isinstance(spec, URDFRobotSpec)
    assert (spec.n, spec.base, spec.tip, spec.gravity) == (7, "panda_link0", "panda_link8", 9.81)
    robot = nsctrl.Robot.panda()
    assert robot.model_id.startswith("urdf7_") and robot.joint_names[0] == "panda_joint1"
    assert robot.manifest["task_dim"] == 3 and robot.J(np.zeros(7)).shape == (6, 7)
    # the hand and fingers are carried by link 7: its mass is link 7 + hand + two fingers
    assert robot.p[6] == pytest.approx(0.735522 + 0.73 + 2 * 0.015, rel=1e-12)


def test_robot_toml_pointing_at_a_urdf(tmp_path):
    shutil.copy(PANDA_URDF, tmp_path / "arm.urdf")
    (tmp_path / "arm.toml").write_text(
        'urdf = "arm.urdf"\ntip = "panda_link8"\ngravity = 0.0\n'
        '[payload]\nmass = 0.5\ncom = [0.0, 0.0, 0.05]\n')
    spec = load_robot(tmp_path / "arm.toml")
    assert spec.name == "arm" and spec.gravity == 0.0 and spec.payload.mass == 0.5
    robot = nsctrl.Robot.from_toml(tmp_path / "arm.toml")
    assert robot.model_id == nsctrl.Robot.panda().model_id  # same kinematics: the same library
    assert np.allclose(robot.g(np.full(7, 0.3)), 0.0, atol=1e-15)  # g0 = 0
    assert robot.lib.unpack("robot", None, robot.p)["payload_m"][0] == 0.5  # by name (the Library)


@pytest.mark.parametrize("body, field, problem", [
    ('urdf = "arm.urdf"\ntip = "panda_link8"\ncolour = 1\n', "colour", "unknown key"),
    ('urdf = "arm.urdf"\ngravity = -1.0\n', "gravity", "must be >= 0"),
    ('urdf = "arm.urdf"\ntip = "panda_link8"\n[payload]\nmass = -2.0\n', "payload.mass", "must be >= 0"),
    ('urdf = "arm.urdf"\ntip = "panda_link8"\n[payload]\nmass = 1.0\ninertia = [1, 0, 0, -1, 0, 1]\n',
     "payload.inertia", "not positive semidefinite"),
])
def test_robot_toml_errors(tmp_path, body, field, problem):
    shutil.copy(PANDA_URDF, tmp_path / "arm.urdf")
    (tmp_path / "arm.toml").write_text(body)
    with pytest.raises(ConfigError) as e:
        load_robot(tmp_path / "arm.toml")
    assert e.value.field == field and problem in str(e.value) and "\n" not in str(e.value)


def _sim(tmp_path, *args):
    return subprocess.run([sys.executable, "-m", "nsctrl.sim", *args, "--no-plots", "--out", "out"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)


def test_cli_bad_urdf_is_one_line_and_exit_2(tmp_path):
    (tmp_path / "arm.urdf").write_text('<robot name="x"><link name="a"/><link name="b"/>'
                                       '<joint name="j" type="floating"><parent link="a"/>'
                                       '<child link="b"/></joint></robot>')
    (tmp_path / "arm.toml").write_text('urdf = "arm.urdf"\n')
    (tmp_path / "sc.toml").write_text(PAPER.replace('preset = "paper"', 'file = "arm.toml"'))
    r = _sim(tmp_path, "sc.toml")
    assert r.returncode == 2, r.stderr
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert "arm.urdf" in lines[0] and "'j'" in lines[0] and "floating" in lines[0], lines[0]
    assert not (tmp_path / "out").exists()


def test_cli_planar_scenario_on_a_urdf_arm_names_the_field(tmp_path):
    shutil.copy(PANDA_URDF, tmp_path / "arm.urdf")
    (tmp_path / "arm.toml").write_text('urdf = "arm.urdf"\ntip = "panda_link8"\n')
    (tmp_path / "sc.toml").write_text(PAPER.replace('preset = "paper"', 'file = "arm.toml"'))
    r = _sim(tmp_path, "sc.toml")
    assert r.returncode == 2
    (line,) = r.stderr.splitlines()
    assert line.endswith("sc.toml: initial.q = ['pi/3', '-pi/6', 'pi/6', 'pi/6']: expected 7 "
                         "entries (one per joint), got 4"), line


def test_payload_inertia_must_satisfy_the_triangle_inequality():
    from nsctrl.spec import Payload

    with pytest.raises(ConfigError, match="breaks the triangle inequality"):
        Payload.of({"mass": 1.0, "inertia": [1.0, 0, 0, 1.0, 0, 3.0]})
    assert Payload.of({"mass": 1.0, "inertia": [1.0, 0, 0, 1.0, 0, 2.0]}).inertia[-1] == 2.0
