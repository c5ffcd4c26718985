"""The front door: every public name imports from ``mm_drake``, and each is the object its
module defines; importing mm_drake alone loads neither Drake's systems nor matplotlib."""

import importlib
import subprocess
import sys

import mm_drake


def test_every_public_name_resolves_to_its_definition():
    for name in mm_drake.__all__:
        if name == "__version__":
            continue
        value = getattr(mm_drake, name)
        # a class or function: the module that defines it; a value (PAPER_EXAMPLE, a
        # Scenario): the module the front door names, which must hold that very object
        defined_in = (getattr(value, "__module__", None) if isinstance(value, type) or callable(
            value) else mm_drake._EXPORTS.get(name))
        if defined_in is not None and defined_in.startswith("mm_drake"):
            assert getattr(importlib.import_module(defined_in), name) is value, name
    assert set(dir(mm_drake)) >= set(mm_drake.__all__)
    assert mm_drake.PioneerCyton5Dof().model.num_positions() == 5


def test_unknown_names_raise_attribute_error():
    try:
        mm_drake.NoSuchThing  # noqa: B018
    except AttributeError as err:
        assert "NoSuchThing" in str(err)
    else:
        raise AssertionError("expected AttributeError")


def test_importing_the_package_is_cheap():
    code = ("import sys, mm_drake; print(int('matplotlib' in sys.modules), "
            "int('pydrake.systems.framework' in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["0", "0"], out


def test_no_module_imports_another_modules_private_names():
    """A name one module needs from another is part of that module's interface: public, with a
    docstring. (Scanned from the source, so a new module is covered when it is added.)"""
    import ast
    from pathlib import Path

    root = Path(mm_drake.__file__).parent
    offences = []
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("mm_drake"):
                offences += [f"{path.relative_to(root)}: {node.module}.{a.name}"
                             for a in node.names if a.name.startswith("_")
                             and not a.name.startswith("__")]
    assert not offences, offences
