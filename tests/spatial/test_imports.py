"""The spatial model package stays independent of plotting and of the analyses' private names.

Every module of :mod:`drumflow.spatial` but ``figures.py`` (the model, the runs, the steady
profile, the sizes, the transition and the compiled kernels) is parsed, its imports (at module
level and inside functions) are resolved to absolute module names, and none may reach
``drumflow.plotting`` or a ``_``-prefixed name (or module) of ``drumflow.analysis``. Figures
belong in ``spatial/figures.py`` or in ``drumflow/plotting/spatial.py``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import drumflow.spatial

SPATIAL = Path(drumflow.spatial.__file__).parent
#: The modules allowed to import plotting: the figures of the spatial drum.
FIGURES = {"figures.py"}
MODEL_MODULES = sorted(p for p in SPATIAL.rglob("*.py") if p.relative_to(SPATIAL).as_posix() not in FIGURES)


def _module_name(path: Path) -> tuple[str, bool]:
    """The dotted name of the module at ``path`` under ``src/``, and whether it is a package's ``__init__``."""
    rel = path.relative_to(SPATIAL.parent.parent).with_suffix("")
    parts = list(rel.parts)
    is_pkg = parts[-1] == "__init__"
    if is_pkg:
        parts.pop()
    return ".".join(parts), is_pkg


def _resolve(node: ast.ImportFrom, module: str, is_pkg: bool) -> str:
    if node.level == 0:
        return node.module or ""
    package = module.split(".") if is_pkg else module.split(".")[:-1]
    base = package[: len(package) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _under(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


def _private_analysis(name: str) -> bool:
    """A module under ``drumflow.analysis`` with a ``_``-prefixed component."""
    return _under(name, "drumflow.analysis") and any(p.startswith("_") for p in name.split(".")[2:])


def violations(source: str, module: str, is_pkg: bool = False) -> list[str]:
    """The imports of ``source`` (the text of ``module``) that break the rule, as readable strings."""
    bad = []
    analysis_aliases = set()  # local names bound to a module of drumflow.analysis
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            for a in node.names:
                if _under(a.name, "drumflow.plotting"):
                    bad.append(f"line {node.lineno}: import {a.name}")
                elif _private_analysis(a.name):
                    bad.append(f"line {node.lineno}: import {a.name}")
                elif _under(a.name, "drumflow.analysis") and a.asname:
                    analysis_aliases.add(a.asname)
        elif isinstance(node, ast.ImportFrom):
            src = _resolve(node, module, is_pkg)
            for a in node.names:
                full = f"{src}.{a.name}"
                if _under(src, "drumflow.plotting") or _under(full, "drumflow.plotting"):
                    bad.append(f"line {node.lineno}: from {src} import {a.name}")
                elif _under(src, "drumflow.analysis") or _under(full, "drumflow.analysis"):
                    if _private_analysis(src) or a.name.startswith("_"):
                        bad.append(f"line {node.lineno}: from {src} import {a.name}")
                    else:
                        analysis_aliases.add(a.asname or a.name)
    for node in ast.walk(ast.parse(source)):
        # hysteresis._check_ramp through a module imported whole
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id in analysis_aliases
            and node.attr.startswith("_")
        ):
            bad.append(f"line {node.lineno}: {node.value.id}.{node.attr}")
    return bad


def test_the_model_modules_are_found():
    names = {p.relative_to(SPATIAL).as_posix() for p in MODEL_MODULES}
    assert {"model.py", "simulate.py", "steady.py", "sizes.py", "transition.py", "_kernels/__init__.py"} <= names
    assert "figures.py" not in names
    assert len([n for n in names if n.startswith("_kernels/")]) > 5


@pytest.mark.parametrize("path", MODEL_MODULES, ids=lambda p: p.relative_to(SPATIAL).as_posix())
def test_no_plotting_and_no_private_analysis_name(path):
    module, is_pkg = _module_name(path)
    assert violations(path.read_text(), module, is_pkg) == []


@pytest.mark.parametrize(
    "source",
    [
        "from ..plotting.spatial import kymograph",
        "from .. import plotting",
        "import drumflow.plotting.spatial as P",
        "def f():\n    from ..analysis.hysteresis import _check_ramp, read_transitions",
        "from ..analysis import _checks",
        "from ..analysis._checks import check_model",
        "from ..analysis import hysteresis\nhysteresis._check_ramp(1, 0, 0, 1, 0)",
        "import drumflow.analysis.hysteresis as H\nH._stop_times(None)",
    ],
)
def test_the_check_sees_a_violation(source):
    assert violations(source, "drumflow.spatial.transition")


@pytest.mark.parametrize(
    ("source", "module"),
    [
        ("from ..analysis.hysteresis import read_transitions", "drumflow.spatial.transition"),
        ("from ..analysis.statistics import tail_fit", "drumflow.spatial.sizes"),
        ("from .._equations import jacobian", "drumflow.spatial.simulate"),
        ("from ..._kernels import omega_at", "drumflow.spatial._kernels.dopri5"),
        ("from .simulate import _regime", "drumflow.spatial.transition"),
    ],
)
def test_the_check_lets_public_analysis_and_private_model_names_pass(source, module):
    assert violations(source, module) == []


def test_relative_imports_resolve_from_modules_and_packages():
    node = ast.parse("from ... import _dopri").body[0]
    assert _resolve(node, "drumflow.spatial._kernels.dopri5", False) == "drumflow"
    node = ast.parse("from .layout import NREC").body[0]
    assert _resolve(node, "drumflow.spatial._kernels", True) == "drumflow.spatial._kernels.layout"
    assert _module_name(SPATIAL / "_kernels" / "__init__.py") == ("drumflow.spatial._kernels", True)
