"""The package's shape: module-level imports inside drumflow form no cycle, and start-up stays light."""

import ast
import subprocess
import sys
from pathlib import Path

import drumflow

ROOT = Path(drumflow.__file__).resolve().parent


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path, name: str) -> set[str]:
    """drumflow modules imported at module level (not inside functions, not under TYPE_CHECKING)."""
    tree = ast.parse(path.read_text())
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out = set()
    for node in tree.body:
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.dump(node.test):
            continue
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod.startswith("drumflow"):
                for alias in node.names:  # `from . import x` imports the submodule x
                    sub = f"{mod}.{alias.name}"
                    out.add(sub if (ROOT.parent / sub.replace(".", "/")).with_suffix(".py").exists()
                            or (ROOT.parent / sub.replace(".", "/")).is_dir() else mod)  # fmt: skip
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("drumflow")}
    return out - {name}


def test_no_import_cycles():
    graph = {}
    for path in ROOT.rglob("*.py"):
        name = _module_name(path)
        graph[name] = _imports(path, name)
    # a package's __init__ may re-export its submodules; a submodule importing its own package's
    # __init__ would close a loop through it, which is what this test is for
    state: dict[str, int] = {}
    cycles = []

    def visit(n, stack):
        state[n] = 1
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 1:
                cycles.append(stack[stack.index(m) :] + [m])
            elif m in graph and state.get(m) is None:
                visit(m, stack)
        stack.pop()
        state[n] = 2

    for n in sorted(graph):
        if state.get(n) is None:
            visit(n, [])
    assert not cycles, cycles


def test_the_command_line_starts_without_the_heavy_libraries():
    code = (
        "import sys\n"
        "from drumflow.cli import main\n"
        "from drumflow import DrumModel\n"
        "DrumModel().constants()\n"
        "heavy = [m for m in ('numba', 'pandas', 'matplotlib', 'scipy', 'xarray', 'dask', 'pyarrow') if m in sys.modules]\n"
        "print(','.join(heavy))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "", out


def test_simulate_to_parquet_does_not_import_pandas(tmp_path):
    """The command users call first writes its table from arrays: pandas is a sixth of its fixed cost."""
    out = tmp_path / "t.parquet"
    code = (
        "import sys\n"
        "from drumflow.cli import main\n"
        f"main(['simulate', '--omega', '3e-4', '--noise', '1e-8', '-n', '20', '--seed', '1', '--out', {str(out)!r}, '--quiet'])\n"
        "print('pandas' in sys.modules)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.strip().splitlines()[-1] == "False", res.stdout
    assert out.exists()
