"""diagrams/: the committed closed-loop diagram is generated from the code and not stale."""

import re
from pathlib import Path

import pytest

from mm_drake.analysis.graphviz import NormalizeGraphvizIds
from mm_drake.scenarios.paper_example import PAPER_EXAMPLE

DIAGRAMS = Path(__file__).resolve().parents[1] / "diagrams"


def test_committed_closed_loop_dot_is_current():
    committed = (DIAGRAMS / "closed_loop.dot").read_text(encoding="utf-8")
    fresh = NormalizeGraphvizIds(PAPER_EXAMPLE.Build().diagram.GetGraphvizString())
    assert fresh == committed, (
        "diagrams/closed_loop.dot is stale: regenerate it with `.venv/bin/mm-drake diagram`")


def test_normalized_ids_do_not_depend_on_what_was_built_before():
    first = NormalizeGraphvizIds(PAPER_EXAMPLE.Build().diagram.GetGraphvizString())
    for _ in range(2):
        PAPER_EXAMPLE.Build()  # advances Drake's global system-id counter
    assert NormalizeGraphvizIds(PAPER_EXAMPLE.Build().diagram.GetGraphvizString()) == first


def test_committed_svgs_show_the_systems():
    svg = (DIAGRAMS / "closed_loop.svg").read_text(encoding="utf-8")
    for name in ["MobileManipulatorPlant", "TaskSpaceController", "DesiredPostureSource"]:
        assert name in svg
    sketch = (DIAGRAMS / "robot_sketch.svg").read_text(encoding="utf-8")
    assert sketch.lstrip().startswith("<?xml") and len(sketch) > 10_000
    assert (DIAGRAMS / "robot_sketch.png").stat().st_size > 10_000


def test_generating_twice_gives_the_same_bytes(tmp_path):
    """`mm-drake diagram` is byte-deterministic: no dates, no random SVG ids, no edge order
    that changes from run to run, so that regenerating diagrams/ leaves `git status` clean."""
    from mm_drake.cli import main

    for folder in ("a", "b"):
        assert main(["diagram", "--out", str(tmp_path / folder)]) == 0
    names = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert {"closed_loop.dot", "robot_sketch.svg", "robot_sketch.png"} <= set(names)
    assert names == sorted(p.name for p in (tmp_path / "b").iterdir())
    for name in names:
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name


def _Version(text, pattern):
    match = re.search(pattern, text)
    return match.group(1) if match else None


def test_committed_drawings_are_current_where_the_tools_match(tmp_path):
    """The committed SVG sketch and Graphviz drawing are what this code draws, byte for byte,
    where matplotlib's and Graphviz's versions are those that drew them (other versions render
    differently)."""
    import shutil

    import matplotlib

    from mm_drake.cli import main

    assert main(["diagram", "--out", str(tmp_path)]) == 0
    checked = 0
    sketch = (DIAGRAMS / "robot_sketch.svg").read_text(encoding="utf-8")
    if _Version(sketch, r"Matplotlib v([0-9.]+)") == matplotlib.__version__:
        for name in ("robot_sketch.svg", "robot_sketch.png"):
            assert (tmp_path / name).read_bytes() == (DIAGRAMS / name).read_bytes(), (
                f"diagrams/{name} is stale: regenerate it with `.venv/bin/mm-drake diagram`")
        checked += 1
    svg = (DIAGRAMS / "closed_loop.svg").read_text(encoding="utf-8")
    fresh = tmp_path / "closed_loop.svg"
    if shutil.which("dot") and fresh.exists() and (
            _Version(svg, r"graphviz version ([0-9.]+)")
            == _Version(fresh.read_text(encoding="utf-8"), r"graphviz version ([0-9.]+)")):
        assert fresh.read_bytes() == (DIAGRAMS / "closed_loop.svg").read_bytes(), (
            "diagrams/closed_loop.svg is stale: regenerate it with `.venv/bin/mm-drake diagram`")
        checked += 1
    if not checked:
        pytest.skip("other matplotlib and Graphviz versions than those that drew diagrams/")
