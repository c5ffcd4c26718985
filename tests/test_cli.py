"""The command line: verify's table and exit status, bad arguments without tracebacks."""

import json
import subprocess
import sys

import pytest

from mm_drake.cli import main


def test_verify_json_all_pass(capsys):
    assert main(["verify", "--quick", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["passed"] is True
    names = [c["name"] for c in out["checks"]]
    assert any("AutoDiffXd" in n for n in names)
    assert any("MultibodyPlant" in n for n in names)
    assert any("energy conserved" in n for n in names)
    assert any("KKT" in n for n in names)
    assert all(c["passed"] for c in out["checks"])


def test_verify_table(capsys):
    assert main(["verify", "--quick"]) == 0
    out = capsys.readouterr().out
    assert "largest error" in out and "checks passed" in out
    rows = [line for line in out.splitlines() if "e-" in line or "e+" in line]
    assert len(rows) >= 10 and all(line.rstrip().endswith("yes") for line in rows)


def test_verify_exit_status_is_nonzero_when_a_check_fails(capsys, monkeypatch):
    from mm_drake import cli
    from mm_drake.verification import CheckResult

    monkeypatch.setattr(cli, "_RunChecks", lambda model, quick: [
        CheckResult("ok", 0.0, 1.0, 1, "x"), CheckResult("broken", 2.0, 1.0, 1, "x")])
    assert main(["verify"]) == 1
    assert "FAILED: broken" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["verify", "--preset", "nope"], "unknown preset 'nope'"),
    (["verify", "--task", "position"], "cannot move the task coordinate"),
    (["verify", "--convention", "craig"], "invalid choice: 'craig'"),
    (["frobnicate"], "invalid choice: 'frobnicate'"),
])
def test_bad_arguments_give_one_line_error_and_usage_hint(argv, message):
    proc = subprocess.run([sys.executable, "-m", "mm_drake.cli", *argv], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2
    assert message in proc.stderr
    assert "--help" in proc.stderr
    assert "Traceback" not in proc.stderr
