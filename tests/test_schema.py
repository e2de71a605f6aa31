"""The avalanche tables' columns are defined once (:mod:`drumflow.schema`), and everything that names them follows.

(a) The schema against every place that consumes it: the names and row widths the kernels and
the tables use, the offset constants (``0..n-1``, no gaps, no repeats, one for every kernel
column), the row writers (each writes every kernel column, by its constant), units, kinds and
descriptions, the docs, and the tables that the fast path, dopri5, Heun and the spatial drum
return (exactly the schema's columns and dtypes, values that fit each column's meaning).

(b) The how-to ``docs/howto/adding-a-column.md``: its diffs, applied to a copy of the package,
add its toy column ``t_A``. The derived names, offsets, units, specs and the check on reading
follow from the schema entry alone (no kernel is compiled), and the checks of (a) report the
kernel lines missing until the how-to's kernel diffs are applied.
"""

from __future__ import annotations

import ast
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import drumflow as df
from drumflow import schema as S
from drumflow.io import check_table_values
from drumflow.model import ParameterError
from drumflow.spatial import SpatialModel, simulate_spatial

ROOT = Path(__file__).resolve().parents[1]
HOWTO = ROOT / "docs/howto/adding-a-column.md"

#: The row writers: file, function, and the table whose kernel row it fills.
WRITERS = [
    ("src/drumflow/_kernels.py", "write_row", "table"),
    ("src/drumflow/spatial/_kernels/episodes.py", "ep_stop", "spatial"),
    ("benchmarks/baseline.py", "heun_avalanches", "table"),
]
#: The docs page that lists a table's columns: the 0-D table's (all its columns), the spatial drum's own.
DOC_PAGES = {"table": "docs/howto/tables.md", "spatial": "docs/spatial.md"}

#: A value each kind accepts, and one it refuses (``check_table_values``).
GOOD = {"time": 1.0, "duration": 2.0, "angle": 0.5, "velocity": 0.2, "drive": 3e-4, "index": 2, "count": 3, "mass": 0.1}
BAD = {
    "time": np.inf,
    "duration": -1.0,
    "angle": 2.0,
    "velocity": -0.5,
    "drive": -1e-4,
    "index": 0.5,
    "count": -1.0,
    "mass": np.nan,
}

#: What the package derives from its schema, as JSON; run in this process and in a copy of the package.
FACTS_SCRIPT = r"""
import json
import numpy as np
import pandas as pd
import drumflow
from drumflow import _fastkernel as FK, _kernels as K, avalanches as A, io, schema as S
from drumflow.spatial import _kernels as SK, simulate as SS
import baseline  # benchmarks/ is on the path

def cols(t):
    return [[c.name, c.dtype.str, c.kind, c.units, c.description, c.kernel] for c in t.columns]

def refused(name, value):
    try:
        io.check_table_values(pd.DataFrame({name: [value]}))
    except io.ParameterError as exc:
        return str(exc)
    return None

GOOD, BAD = json.loads(__GOOD__), json.loads(__BAD__)
FACTS = {
    "table": cols(S.TABLE),
    "spatial": cols(S.SPATIAL_TABLE),
    "offsets": {k: getattr(S, k) for k in dir(S) if k.startswith("ROW_")},
    "names": {
        "avalanches.KERNEL_COLUMNS": A.KERNEL_COLUMNS,
        "avalanches.COLUMNS": A.COLUMNS,
        "drumflow.COLUMNS": drumflow.COLUMNS,
        "_kernels.ROW_COLUMNS": K.ROW_COLUMNS,
        "baseline.COLUMNS": baseline.COLUMNS,
        "spatial.COLUMNS": SS.COLUMNS,
        "spatial._kernels.ROW_COLUMNS": SK.ROW_COLUMNS,
        "avalanches.PHASES": A.PHASES,
    },
    "widths": {"_kernels.NROW": K.NROW, "_fastkernel.NROW": FK.NROW, "schema.NROW": S.NROW,
               "spatial._kernels.NROW": SK.NROW, "schema.SPATIAL_NROW": S.SPATIAL_NROW},
    "specs": io.COLUMN_SPECS,
    "units": {c.name: [io.UNITS.get(c.name), io.units_of(c.name), io.units_of(c.name + "_mean")] for c in S.ALL_COLUMNS},
    "rules": sorted(io._KIND_RULES),
    "built": {k: v.dtype.str for k, v in A.columns(np.zeros((2, K.NROW))).items()},
    "built_spatial": {k: v.dtype.str for k, v in S.SPATIAL_TABLE.arrays(np.zeros((2, SK.NROW)), chain=[0, 1]).items()},
    "accepted": {c.name: refused(c.name, GOOD.get(c.kind)) for c in S.ALL_COLUMNS},
    "refused": {c.name: refused(c.name, BAD.get(c.kind, np.nan)) for c in S.ALL_COLUMNS},
}
"""


def _script() -> str:
    return FACTS_SCRIPT.replace("__GOOD__", repr(json.dumps(GOOD))).replace("__BAD__", repr(json.dumps(BAD)))


def facts_here() -> dict:
    """The facts of the package under test, in this process (benchmarks/ on the path for the baseline)."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        ns: dict = {}
        exec(_script(), ns)  # the same script as in the copy of the package (facts_of_copy)
    finally:
        sys.path.remove(str(ROOT / "benchmarks"))
    return json.loads(json.dumps(ns["FACTS"]))


def facts_of_copy(root: Path) -> dict:
    """The facts of a copy of the package at ``root`` (``src/``, ``benchmarks/``), in a process of its own."""
    env = {
        **os.environ,
        "PYTHONPATH": f"{root / 'src'}{os.pathsep}{root / 'benchmarks'}",
        "NUMBA_CACHE_DIR": str(root / "nb"),
    }
    code = _script() + "\nprint(json.dumps(FACTS))\n"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=root, timeout=120)
    assert res.returncode == 0, res.stderr[-3000:]
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert out["offsets"], "the copy's schema has no offsets"
    return out


def check_facts(f: dict) -> None:
    """Everything derived agrees with the schema, and the schema is well formed."""
    table, spatial = f["table"], f["spatial"]
    names = [c[0] for c in table]
    kernel = [c[0] for c in table if c[5]]
    sp_names = [c[0] for c in spatial]
    sp_kernel = [c[0] for c in spatial if c[5]]
    # the kernel columns come first, then those Python adds (chain)
    assert names == kernel + [c[0] for c in table if not c[5]] and names[-1] == "chain"
    assert sp_names == sp_kernel + [c[0] for c in spatial if not c[5]] and sp_names[-1] == "chain"
    # the spatial table extends the 0-D one: the same kernel columns first, at the same offsets, the same definitions
    assert spatial[: len(kernel)] == table[: len(kernel)] and spatial[-1] == table[-1]
    assert len(sp_kernel) > len(kernel)
    # the names every module uses
    n = f["names"]
    assert n["avalanches.KERNEL_COLUMNS"] == n["_kernels.ROW_COLUMNS"] == n["baseline.COLUMNS"] == kernel
    assert n["avalanches.COLUMNS"] == n["drumflow.COLUMNS"] == names
    assert n["spatial.COLUMNS"] == sp_names and n["spatial._kernels.ROW_COLUMNS"] == sp_kernel
    assert set(n["avalanches.PHASES"]) <= set(kernel) and all(
        c[2] == "duration" for c in table if c[0] in n["avalanches.PHASES"]
    )
    # the row widths: the number of kernel columns
    w = f["widths"]
    assert w["_kernels.NROW"] == w["_fastkernel.NROW"] == w["schema.NROW"] == len(kernel)
    assert w["spatial._kernels.NROW"] == w["schema.SPATIAL_NROW"] == len(sp_kernel)
    # one offset constant per kernel column, named after it, its position: 0..n-1 without gaps or repeats
    offsets = f["offsets"]
    assert offsets == {"ROW_" + name.upper(): i for i, name in enumerate(sp_kernel)}
    assert sorted(offsets.values()) == list(range(len(sp_kernel)))
    assert all(offsets["ROW_" + name.upper()] == i for i, name in enumerate(kernel))
    # every column: a dtype of the two, a unit, a description, a kind with a rule on reading
    for name, dtype, kind, units, desc, _ in table + spatial:
        assert dtype in ("<f8", "<i8"), (name, dtype)
        assert units and desc.strip() and kind in f["rules"], name
        assert f["units"][name] == [units, units, units], name  # io.UNITS, units_of, units_of(name_mean)
        assert f["accepted"][name] is None, (name, f["accepted"][name])
        assert f["refused"][name] and f"column {name!r}" in f["refused"][name], name
    assert f["specs"] == {c[0]: [c[2], c[3], c[4]] for c in table}
    # the table built from kernel rows: exactly the columns, in order, of the schema's dtypes
    assert f["built"] == {c[0]: c[1] for c in table}
    assert f["built_spatial"] == {c[0]: c[1] for c in spatial}


def row_writes(path: Path, func: str) -> tuple[set[str], list[str]]:
    """The offsets by which ``func`` in ``path`` writes ``rows[i, ...]``: constant names, and anything else."""
    tree = ast.parse(path.read_text())
    fn = next(node for node in ast.walk(tree) if isinstance(node, ast.FunctionDef) and node.name == func)
    names, other = set(), []
    for node in ast.walk(fn):
        targets = (
            node.targets if isinstance(node, ast.Assign) else [node.target] if isinstance(node, ast.AugAssign) else []
        )
        for t in targets:
            if isinstance(t, ast.Subscript) and isinstance(t.value, ast.Name) and t.value.id == "rows":
                assert isinstance(t.slice, ast.Tuple) and len(t.slice.elts) == 2, ast.unparse(t)
                col = t.slice.elts[1]
                if isinstance(col, ast.Name) and col.id.startswith("ROW_"):
                    names.add(col.id)
                else:
                    other.append(ast.unparse(t))
    return names, other


def missing_writes(root: Path, f: dict) -> dict[str, set[str]]:
    """For each row writer under ``root``, the offset constants of its table's kernel columns it does not write."""
    out = {}
    for file, func, which in WRITERS:
        expected = {"ROW_" + c[0].upper() for c in f[which] if c[5]}
        names, other = row_writes(root / file, func)
        assert not other, f"{file}:{func} writes rows by something other than a ROW_* constant: {other}"
        assert names <= expected, f"{file}:{func} writes {sorted(names - expected)}, not kernel columns of its table"
        out[f"{file}:{func}"] = expected - names
    return out


def code_spans(text: str) -> set[str]:
    """The words of the inline code spans of a Markdown text (```t_B, tau_A``` gives ``t_B`` and ``tau_A``)."""
    return {w for span in re.findall(r"`([^`\n]+)`", text) for w in re.split(r"[,\s]+", span) if w}


def undocumented(root: Path, f: dict) -> dict[str, set[str]]:
    """The columns their table's docs page does not name: all of the 0-D table, the spatial drum's own."""
    own = {c[0] for c in f["spatial"]} - {c[0] for c in f["table"]}
    want = {"table": {c[0] for c in f["table"]}, "spatial": own}
    return {page: want[which] - code_spans((root / page).read_text()) for which, page in DOC_PAGES.items()}


# ----------------------------------------------------------------------------- (a) the schema and its consumers


@pytest.fixture(scope="module")
def facts():
    return facts_here()


def test_everything_derived_agrees_with_the_schema(facts):
    check_facts(facts)


def test_the_schema_refuses_a_malformed_table():
    col = S.TABLE["t_B"]
    with pytest.raises(ValueError, match="defined twice"):
        S.Table("x", (col, col))
    with pytest.raises(ValueError, match="kernel columns come first"):
        S.Table("x", (S.TABLE["chain"], col))
    with pytest.raises(ValueError, match="float64 or int64"):
        S.Table("x", (S.Column("y", np.dtype(np.float32), "time", "1", "y"),))
    with pytest.raises(KeyError, match="not a kernel column"):
        S.TABLE.offset("chain")
    with pytest.raises(TypeError, match="missing \\['chain'\\]"):
        S.TABLE.arrays(np.zeros((1, S.NROW)))
    with pytest.raises(ValueError, match="shape"):
        S.TABLE.arrays(np.zeros((2, S.NROW)), chain=[0])


def test_every_row_writer_writes_every_kernel_column_by_its_constant(facts):
    assert missing_writes(ROOT, facts) == {f"{file}:{func}": set() for file, func, _ in WRITERS}


def test_every_column_is_in_the_docs(facts):
    assert undocumented(ROOT, facts) == {page: set() for page in DOC_PAGES.values()}


def _check_chain_rows(t: pd.DataFrame, chain: int) -> None:
    """Consecutive avalanches of one chain: the next onset is this one's onset plus its slip plus the next loading."""
    r = t[t["chain"] == chain]
    slip = (r["tau_B"] + r["tau_C"] + r["tau_D"]).to_numpy()[:-1]
    gap = np.diff(r["t_B"].to_numpy())
    ok = np.isfinite(slip) & np.isfinite(r["tau_A"].to_numpy()[1:])
    assert ok.sum() >= 2
    np.testing.assert_allclose(gap[ok], slip[ok] + r["tau_A"].to_numpy()[1:][ok], rtol=1e-9)


RUNS_0D = {
    "fast": dict(omega=3e-4, noise=1e-8, avalanches=300, seed=1, chains=2),
    "dopri5": dict(omega=3e-4, avalanches=5),
    "heun": dict(omega=3e-4, noise=1e-8, avalanches=5, seed=1, method="heun"),
}


@pytest.mark.parametrize("method", list(RUNS_0D))
def test_a_run_returns_exactly_the_schema_columns(method):
    run = df.simulate(**RUNS_0D[method])
    assert run.metadata["method"] == method
    expected = {c.name: c.dtype for c in S.TABLE.columns}
    assert {k: v.dtype for k, v in run.columns.items()} == expected and list(run.columns) == list(expected)
    t = run.avalanches
    assert dict(t.dtypes) == expected and list(t.columns) == list(expected)
    # each value where its meaning puts it: a swapped offset breaks one of these
    for chain in np.unique(t["chain"]):
        _check_chain_rows(t, chain)
    assert np.all(t["theta_B"] > t["theta_A"]) and np.all((t["theta_A"] > 0) & (t["theta_B"] < np.pi / 2))
    assert np.all(t["omega_B"] == 3e-4) and np.all((t["v_peak"] >= 0.1) & (t["v_peak"] < 10))
    assert np.all(t["tau_B"] > 0) and all(np.all(t[c].dropna() > 0) for c in ("tau_A", "tau_C", "tau_D"))
    check_table_values(t)  # the check on reading accepts what a run writes


@pytest.mark.parametrize(
    "kwargs",
    [dict(method="dopri5"), dict(method="rk4", noise=1e-8, seed=2, chains=2)],
    ids=["dopri5", "rk4"],
)
def test_a_spatial_run_returns_exactly_the_schema_columns(kwargs):
    run = simulate_spatial(SpatialModel(cells=4), omega=3e-4, avalanches=5, **kwargs)
    t = run.avalanches
    expected = {c.name: c.dtype for c in S.SPATIAL_TABLE.columns}
    assert dict(t.dtypes) == expected and list(t.columns) == list(expected)
    # the onset interface's slip lies within the avalanche; the next onset comes after its end
    phases = (t["tau_B"] + t["tau_C"] + t["tau_D"]).to_numpy()
    ok = np.isfinite(phases)
    assert ok.any() and np.all(phases[ok] <= t["duration"].to_numpy()[ok] * (1 + 1e-12))
    end = (t["t_B"] + t["duration"]).to_numpy()
    for chain in np.unique(t["chain"]):
        c = (t["chain"] == chain).to_numpy()
        np.testing.assert_allclose(t["tau_A"].to_numpy()[c][1:], t["t_B"].to_numpy()[c][1:] - end[c][:-1], rtol=1e-9)
    assert np.all((t["j_first"] <= t["j_B"]) & (t["j_B"] <= t["j_last"]) & (t["j_last"] < 3))
    assert np.all((t["n_slipped"] >= 1) & (t["n_slipped"] <= t["j_last"] - t["j_first"] + 1))
    assert np.all(t["size"] > 0) and np.all(t["omega_B"] == 3e-4) and np.all(t["theta_B"] > t["theta_A"])
    check_table_values(t)


def test_the_check_on_reading_names_the_column_and_its_rule():
    with pytest.raises(ParameterError, match=r"column 'j_B' has 0\.5 in row 1: an index"):
        check_table_values(pd.DataFrame({"tau_D": [1.0], "j_B": [0.5]}))
    with pytest.raises(ParameterError, match=r"column 'chain' has -1 in row 2: an index"):
        check_table_values(pd.DataFrame({"chain": [0, -1]}))


# ----------------------------------------------------------------------------- (b) the how-to's toy column


def diff_blocks(text: str) -> list[tuple[str, list[list[str]]]]:
    """The ``diff`` code blocks of a Markdown text: ``(file, hunks)``, a hunk its lines (`` ``, ``+``, ``-``)."""
    out = []
    for body in re.findall(r"^```diff\n(.*?)^```$", text, flags=re.M | re.S):
        lines = body.splitlines()
        assert lines[0].startswith("--- a/") and lines[1].startswith("+++ b/"), lines[:2]
        hunks: list[list[str]] = []
        for line in lines[2:]:
            if line.startswith("@@"):
                hunks.append([])
            else:
                assert line[:1] in (" ", "+", "-"), line
                hunks[-1].append(line)
        out.append((lines[1][len("+++ b/") :], hunks))
    return out


def apply_diff(root: Path, file: str, hunks: list[list[str]]) -> None:
    """Apply the hunks to ``root / file``: each hunk's old lines (context and ``-``) must occur exactly once."""
    path = root / file
    text = path.read_text()
    for hunk in hunks:
        old = "".join(line[1:] + "\n" for line in hunk if line[0] in " -")
        new = "".join(line[1:] + "\n" for line in hunk if line[0] in " +")
        assert text.count(old) == 1, f"{file}: the how-to's context is not (once) in the file:\n{old}"
        text = text.replace(old, new)
    path.write_text(text)


@pytest.fixture(scope="module")
def copy(tmp_path_factory):
    """A copy of the package, the baseline and the docs pages, to apply the how-to to."""
    root = tmp_path_factory.mktemp("pkg")
    shutil.copytree(ROOT / "src/drumflow", root / "src/drumflow", ignore=shutil.ignore_patterns("__pycache__"))
    (root / "benchmarks").mkdir()
    shutil.copy(ROOT / "benchmarks/baseline.py", root / "benchmarks")
    for page in DOC_PAGES.values():
        (root / page).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / page, root / page)
    return root


def test_the_howto_toy_column_follows_from_one_schema_entry(copy, facts):
    blocks = diff_blocks(HOWTO.read_text())
    files = [file for file, _ in blocks]
    assert files == [
        "src/drumflow/schema.py",
        "src/drumflow/_kernels.py",
        "src/drumflow/spatial/_kernels/episodes.py",
        "benchmarks/baseline.py",
        "docs/howto/tables.md",
    ], files
    # the schema entry alone
    apply_diff(copy, *blocks[0])
    f = facts_of_copy(copy)
    check_facts(f)
    toy = next(c for c in f["table"] if c[0] == "t_A")
    assert toy == ["t_A", "<f8", "time", S.TIME_UNITS, toy[4], True] and toy[4]
    # appended to the 0-D kernel columns: every other 0-D offset as it was, the spatial columns one along
    n0 = facts["widths"]["schema.NROW"]
    assert f["offsets"] == {
        **{k: v for k, v in facts["offsets"].items() if v < n0},
        "ROW_T_A": n0,
        **{k: v + 1 for k, v in facts["offsets"].items() if v >= n0},
    }
    assert f["names"]["avalanches.COLUMNS"] == facts["names"]["avalanches.COLUMNS"][:-1] + ["t_A", "chain"]
    assert f["names"]["spatial.COLUMNS"][n0] == "t_A"
    assert f["widths"]["spatial._kernels.NROW"] == facts["widths"]["spatial._kernels.NROW"] + 1
    assert f["specs"]["t_A"] == ["time", S.TIME_UNITS, toy[4]] and f["units"]["t_A"] == [S.TIME_UNITS] * 3
    assert "column 't_A' has inf in row 1: a time must be finite" in f["refused"]["t_A"]
    assert f["built"]["t_A"] == "<f8"
    # the kernel lines are still to write, and so is the docs' list: the checks of (a) say where
    assert missing_writes(copy, f) == {f"{file}:{func}": {"ROW_T_A"} for file, func, _ in WRITERS}
    assert undocumented(copy, f) == {"docs/howto/tables.md": {"t_A"}, "docs/spatial.md": set()}
    # the how-to's kernel lines and docs line
    for file, hunks in blocks[1:]:
        apply_diff(copy, file, hunks)
    assert missing_writes(copy, f) == {f"{file}:{func}": set() for file, func, _ in WRITERS}
    assert undocumented(copy, f) == {page: set() for page in DOC_PAGES.values()}
    check_facts(facts_of_copy(copy))  # the patched kernel modules still import
