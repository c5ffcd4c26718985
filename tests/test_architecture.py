"""docs/architecture.md is the map of the package: its table of sub-packages lists every part of
mm_drake, in the order of the import graph (each layer imports only the ones above it). Read
from the source, every import counted (at module level, inside functions and under
TYPE_CHECKING alike), so a new module or an arrow upward fails here."""

import ast
import re
from pathlib import Path

import mm_drake

ROOT = Path(mm_drake.__file__).parent
DOC = ROOT.parent / "docs" / "architecture.md"


def _Layers():
    """The table's parts, top first: the first backticked name of each row
    (``mm_drake/codegen/`` -> ``codegen``, ``mm_drake/files.py`` -> ``files``), and the other
    backticked module files of the same cell (``__main__.py``) in the same layer."""
    layers = []
    for line in DOC.read_text().splitlines():
        if not line.startswith("| `mm_drake/"):
            continue
        cell = line.split("|")[1]
        names = re.findall(r"`(?:mm_drake/)?([A-Za-z_]+)(?:/|\.py)`", cell)
        layers.append(names)
    return layers


def _Part(module: str) -> str | None:
    """``mm_drake.control.qp`` -> ``control``; None for the package's own __init__."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[0] == "mm_drake" else None


def _Imports(path: Path):
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module == "mm_drake":  # a sub-module by name, or the front door's names
                yield from (f"mm_drake.{a.name}" for a in node.names
                            if (ROOT / a.name).is_dir() or (ROOT / f"{a.name}.py").exists())
            elif node.module.startswith("mm_drake."):
                yield node.module
        elif isinstance(node, ast.Import):
            yield from (a.name for a in node.names if a.name.startswith("mm_drake."))


def test_the_table_lists_every_part_of_the_package_once():
    listed = [name for layer in _Layers() for name in layer]
    assert len(listed) == len(set(listed)), listed
    parts = {p.stem for p in ROOT.glob("*.py") if p.stem != "__init__"}
    parts |= {p.name for p in ROOT.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert set(listed) == parts, (f"not in docs/architecture.md: {sorted(parts - set(listed))}; "
                                  f"listed but absent: {sorted(set(listed) - parts)}")


def test_no_import_points_upward():
    rank = {name: i for i, layer in enumerate(_Layers()) for name in layer}
    upward = []
    for path in sorted(ROOT.rglob("*.py")):
        me = _Part(".".join(("mm_drake",) + path.relative_to(ROOT).with_suffix("").parts))
        if me is None or me == "__init__":
            continue  # the front door re-exports everything
        for module in _Imports(path):
            target = _Part(module)
            if target is not None and target != me and rank[target] > rank[me]:
                upward.append(f"{path.relative_to(ROOT)} imports {module} ({target} is below "
                              f"{me} in docs/architecture.md)")
    assert not upward, "\n".join(upward)
