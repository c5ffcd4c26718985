"""``mm-drake compare-physics``: the comparison's files and summary, and its errors."""

import json

import pytest

from mm_drake.cli import BuildParser, main
from mm_drake.contact.plots import COMPARISON_STEMS


def test_compare_physics_writes_its_figures_and_summary(tmp_path, capsys):
    out = tmp_path / "cp"
    assert main(["compare-physics", "--duration", "3", "--time-step", "0.01", "--limits",
                 "--animation", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "ideal model holds (<= 1 % of the path)       yes" in printed
    assert "wheels roll (slip <= 1 mm/s + artefact)      yes" in printed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["ideal_model_holds"] is True
    assert summary["mu"] == 1.0 and summary["contact_parameters"]["time_step"] == 0.01
    assert summary["prediction_error"]["end_effector_max_percent_of_distance"] < 1.0
    assert 0.9 < summary["friction_budget"]["wheel_weight_share"] < 1.0
    names = {p.name for p in out.iterdir()}
    for stem in [*COMPARISON_STEMS, "physics_limits"]:
        assert {f"{stem}.png", f"{stem}.svg"} <= names
    html = (out / "physics_animation.html").read_text()
    assert html.startswith("<!DOCTYPE html>") and len(html) > 1e6
    assert sorted(summary["files"]) == sorted(str(p) for p in out.iterdir())


def test_compare_physics_runs_tiago_with_its_pose_task(tmp_path, capsys):
    """TIAGo's task is the 6-D pose on SO(3): the circle is a pose trajectory (ω_d in the rate
    rows), and with the URDF's joint damping left out of the twin, as of the ideal model, the
    end effector agrees to well under 1 % of its path (0.03 % at 1 ms over 10 s, measured)."""
    out = tmp_path / "cp"
    assert main(["compare-physics", "--robot", "tiago", "--duration", "3", "--time-step",
                 "0.005", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["ideal_model_holds"] is True
    assert summary["prediction_error"]["end_effector_max_percent_of_distance"] < 0.2
    assert 0.3 < summary["friction_budget"]["wheel_weight_share"] < 0.4


@pytest.mark.parametrize("argv, message", [
    (["--mu", "-1"], "expected a friction coefficient"),
    (["--time-step", "0"], "expected a finite number > 0"),
    (["--speed", "x"], "expected a finite number >= 0"),
])
def test_compare_physics_bad_arguments(argv, message, capsys):
    with pytest.raises(SystemExit) as info:
        main(["compare-physics", *argv])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("robot", ["ridgeback_ur5", "pr2", "tiago_pro"])
def test_compare_physics_refuses_a_robot_without_a_wheel_level_model(robot, tmp_path, capsys):
    """Omnidirectional presets have no wheel-level model: one line that says which robots
    have one."""
    assert main(["compare-physics", "--robot", robot, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"mm-drake compare-physics: error: the preset {robot!r} has no "
                          "wheel-level model") and len(err.strip().splitlines()) == 1
    assert "the presets pioneer and tiago, or a robot file with base = 'differential_drive'" \
        in err


def test_compare_physics_refuses_a_bad_out_before_any_work(tmp_path, capsys):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    assert main(["compare-physics", "--out", str(a_file)]) == 2
    err = capsys.readouterr().err
    assert "is an existing file, not a folder" in err and len(err.strip().splitlines()) == 1


def test_compare_physics_defaults():
    args = BuildParser().parse_args(["compare-physics"])
    assert (args.robot, args.mu, args.time_step, args.approximation, args.duration) == (
        "pioneer", 1.0, 1e-3, "sap", 10.0)


def test_the_library_refuses_a_robot_without_a_wheel_level_model():
    """``mm_drake.robots.MakeWheelLevelRobot``: the same refusal from Python, worded for its
    own purpose (compare-physics gives its own)."""
    from mm_drake.robots import MakeWheelLevelRobot

    with pytest.raises(ValueError, match=r"the preset 'pr2' has no wheel-level model; the wheel "
                                         r"level \(the wheels' angles in q") as info:
        MakeWheelLevelRobot("pr2")
    assert "the presets pioneer and tiago, or a robot file with base = 'differential_drive'" \
        in str(info.value)
    with pytest.raises(ValueError, match=r"^the preset 'pr2' has no wheel-level model; a twin"):
        MakeWheelLevelRobot("pr2", purpose="a twin")
