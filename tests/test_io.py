"""Table IO: one atomic writer (modes, all-or-nothing), CSV cut short, the metadata sidecar, old tables."""

from __future__ import annotations

import json
import os
import stat
import warnings

import numpy as np
import pandas as pd
import pytest

import drumflow as df
from drumflow import ParameterError
from drumflow.cli import main
from drumflow.io import (
    atomic_write,
    read_table,
    save_figure,
    sidecar_path,
    write_json_atomic,
    write_table,
)


def run_cli(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


@pytest.fixture
def umask022():
    old = os.umask(0o022)
    yield
    os.umask(old)


@pytest.fixture(scope="module")
def avalanche_table():
    run = df.simulate(omega=3e-4, noise=1e-8, avalanches=12, seed=3, chains=2)
    return run.avalanches, run.metadata


def snapshot(folder):
    return {p.name: (p.read_bytes(), mode(p)) for p in sorted(folder.iterdir())}


# ----------------------------------------------------------------------------- the atomic writer


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002])
def test_new_files_honour_the_umask(tmp_path, avalanche_table, umask):
    import matplotlib.pyplot as plt

    table, meta = avalanche_table
    old = os.umask(umask)
    try:
        written = write_table(tmp_path / "t.csv", table, meta) + write_table(tmp_path / "t.parquet", table, meta)
        write_json_atomic(tmp_path / "results.json", {"x": 1.0})
        fig = plt.figure()
        save_figure(fig, tmp_path / "f.png", dpi=50)
        plt.close(fig)
    finally:
        os.umask(old)
    files = [*written, tmp_path / "results.json", tmp_path / "f.png"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in files)  # no temporary left
    for p in files:
        assert mode(p) == 0o666 & ~umask, p


def test_overwriting_keeps_the_mode(tmp_path, avalanche_table, umask022):
    table, meta = avalanche_table
    for name in ("t.csv", "t.parquet"):
        write_table(tmp_path / name, table, meta)
    write_json_atomic(tmp_path / "results.json", {})
    for p in tmp_path.iterdir():
        os.chmod(p, 0o640)
    write_table(tmp_path / "t.csv", table.iloc[:5], meta)
    write_table(tmp_path / "t.parquet", table.iloc[:5], meta)
    write_json_atomic(tmp_path / "results.json", {"y": 2})
    for p in tmp_path.iterdir():
        assert mode(p) == 0o640, p
    assert len(read_table(tmp_path / "t.csv")[0]) == 5


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "x.json"
    target.write_text("old\n")

    def half(tmp):
        with open(tmp, "w") as fh:
            fh.write("new, but not all of it")
        raise OSError(28, "No space left on device")

    with pytest.raises(ParameterError, match="could not write file .*x.json.*no space left on device") as exc:
        atomic_write(target, half)
    assert "\n" not in str(exc.value)
    assert [p.name for p in tmp_path.iterdir()] == ["x.json"] and target.read_text() == "old\n"

    def interrupted(tmp):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_write(target, interrupted)
    assert [p.name for p in tmp_path.iterdir()] == ["x.json"] and target.read_text() == "old\n"


def test_table_and_sidecar_are_written_together(tmp_path, avalanche_table, monkeypatch):
    """A CSV and its sidecar: both or neither (a failure in either keeps the old pair)."""
    table, meta = avalanche_table
    p = tmp_path / "t.csv"
    write_table(p, table, meta)
    before = snapshot(tmp_path)

    def boom(self, path, *a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(pd.DataFrame, "to_csv", boom)
    with pytest.raises(ParameterError, match="no space left"):
        write_table(p, table.iloc[:3], meta)
    assert snapshot(tmp_path) == before


def test_sweep_store_uses_the_one_writer():
    from drumflow import io
    from drumflow.sweep import store

    assert store.atomic_write is io.atomic_write and store._oserror is io.write_error


def test_figure_suffix_and_overwrite(tmp_path):
    import matplotlib.pyplot as plt

    fig = plt.figure()
    with pytest.raises(ParameterError, match="use a .png, .pdf or .svg"):
        save_figure(fig, tmp_path / "f.jpg")
    save_figure(fig, tmp_path / "f.svg")
    with pytest.raises(ParameterError, match="exists"):
        save_figure(fig, tmp_path / "f.svg", overwrite=False)
    plt.close(fig)
    assert (tmp_path / "f.svg").read_text().lstrip().startswith("<?xml")


# ----------------------------------------------------------------------------- a CSV cut short


def cut(path, n_bytes_from_end: int) -> None:
    data = path.read_bytes()
    path.write_bytes(data[:-n_bytes_from_end])


@pytest.mark.parametrize(
    "how, words",
    [
        ("mid_field", ["ends in the middle of a line", "cut short"]),  # a truncated download
        ("mid_row_newline", ["last row has", "fields", "cut short"]),  # cut, then a newline added
        ("whole_rows", ["has 10 rows", "records 12"]),  # cut at a line end: the sidecar's count tells
    ],
)
def test_a_cut_csv_is_refused(tmp_path, avalanche_table, how, words):
    table, meta = avalanche_table
    p = tmp_path / "t.csv"
    write_table(p, table, meta)
    lines = p.read_bytes().split(b"\n")
    if how == "mid_field":
        cut(p, 30)  # into tau_D ... of the last row
    elif how == "mid_row_newline":
        last = lines[-2]
        p.write_bytes(b"\n".join(lines[:-2]) + b"\n" + last[: last.index(b",", 40)] + b"\n")
    else:
        p.write_bytes(b"\n".join(lines[:-3]) + b"\n")
    with pytest.raises(ParameterError) as exc:
        read_table(p)
    msg = str(exc.value)
    assert "\n" not in msg and str(p) in msg and all(w in msg for w in words), msg


def test_stats_from_a_cut_csv_exits_2_with_one_line(capsys, tmp_path, avalanche_table):
    table, meta = avalanche_table
    p = tmp_path / "t.csv"
    write_table(p, table, meta)
    cut(p, 25)
    before = snapshot(tmp_path)
    code, out, err = run_cli(capsys, "stats", "--from", p, "--figure", tmp_path / "f.png", "--json")
    lines = err.strip().splitlines()
    assert code == 2 and out == "" and len(lines) == 1 and "cut short" in lines[0] and "Traceback" not in err
    assert snapshot(tmp_path) == before  # no figure written, the table untouched


def test_a_csv_without_line_end_but_complete_says_how_to_fix_it(tmp_path, avalanche_table):
    table, _ = avalanche_table
    p = tmp_path / "hand.csv"
    p.write_text(table.to_csv(index=False).rstrip("\n"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(ParameterError, match="end it with a newline"):
            read_table(p)


def test_an_empty_csv_is_refused(tmp_path):
    p = tmp_path / "e.csv"
    p.write_text("")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(ParameterError, match="is empty"):
            read_table(p)


# ----------------------------------------------------------------------------- the sidecar and old tables


def test_sidecar_records_rows_and_columns(tmp_path, avalanche_table):
    table, meta = avalanche_table
    p = tmp_path / "t.csv"
    write_table(p, table, meta)
    side = json.loads(sidecar_path(p).read_text())
    assert sidecar_path(p).name == "t.csv.meta.json"
    assert side["table"] == {"rows": len(table), "columns": list(table.columns)}
    back, m = read_table(p)
    pd.testing.assert_frame_equal(back, table, check_dtype=False)
    assert m["noise"] == 1e-8 and m["method"] == "fast"


def test_a_csv_without_its_sidecar_warns_once_and_is_read(tmp_path, avalanche_table):
    table, meta = avalanche_table
    p = tmp_path / "t.csv"
    write_table(p, table, meta)
    sidecar_path(p).unlink()
    seen = []
    back, m = read_table(p, warn=seen.append)
    assert m == {} and len(back) == len(table)
    assert len(seen) == 1 and "no metadata sidecar" in seen[0] and "t.csv.meta.json" in seen[0]
    with pytest.warns(UserWarning, match="no metadata sidecar"):
        read_table(p)


def test_stats_from_a_csv_without_sidecar_warns_one_line(capsys, tmp_path, avalanche_table):
    table, meta = avalanche_table
    p = tmp_path / "t.csv"
    write_table(p, table, meta)
    sidecar_path(p).unlink()
    code, out, err = run_cli(capsys, "stats", "--from", p, "--json")
    lines = err.strip().splitlines()
    assert code == 0 and json.loads(out)["n_avalanches"] == len(table)
    assert len(lines) == 1 and lines[0].startswith("drumflow: warning:") and "no metadata sidecar" in lines[0]
    write_table(p, table, meta)
    code, out, err = run_cli(capsys, "stats", "--from", p, "--json")
    assert code == 0 and err == "" and json.loads(out)["noise"] == 1e-8


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_old_tables_without_chain_get_chain_0(tmp_path, avalanche_table, suffix):
    table, meta = avalanche_table
    old = table.drop(columns="chain")
    p = tmp_path / f"old{suffix}"
    write_table(p, old, {k: v for k, v in meta.items() if k != "chains"})
    back, _ = read_table(p)
    assert list(back.columns) == list(table.columns) and (back["chain"] == 0).all()
    samples = pd.DataFrame({"t": [0.0, 1.0], "v": [0.0, 0.0], "theta": [0.6, 0.6], "omega": [3e-4, 3e-4]})
    write_table(tmp_path / f"s{suffix}", samples, {})
    assert "chain" not in read_table(tmp_path / f"s{suffix}")[0].columns  # not an avalanche table


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_fast_path_tables_record_method_and_step_control_not_dt(capsys, tmp_path, suffix):
    p = tmp_path / f"t{suffix}"
    code, out, err = run_cli(capsys, "simulate", "--omega", "3e-4", "--noise", "1e-8", "-n", "100", "--out", p, "-q")
    assert code == 0, err
    table, meta = read_table(p)
    assert meta["method"] == "fast" and "dt" not in meta
    assert {"rtol", "atol", "h_min", "h_max"} <= set(meta["step_control"]) and meta["table"]["rows"] == 100
    if suffix == ".csv":
        assert json.loads(sidecar_path(p).read_text())["method"] == "fast"
    assert len(table) == 100


def test_stats_out_records_the_integrator_it_ran(capsys, tmp_path):
    p = tmp_path / "s.csv"
    code, _, err = run_cli(capsys, "stats", "-n", "40", "--out", p, "--json", "-q")
    assert code == 0, err
    meta = read_table(p)[1]
    assert meta["method"] == "fast" and "dt" not in meta and "step_control" in meta
    code, _, err = run_cli(capsys, "stats", "-n", "5", "--method", "heun", "--dt", "0.1", "--out", p, "--json", "-q")
    assert code == 0, err
    meta = read_table(p)[1]
    assert meta["method"] == "heun" and meta["dt"] == 0.1 and "step_control" not in meta


def test_round_trip_is_exact(tmp_path, avalanche_table):
    table, meta = avalanche_table
    write_table(tmp_path / "t.csv", table, meta)
    back, _ = read_table(tmp_path / "t.csv")
    for c in table.columns:
        np.testing.assert_array_equal(back[c].to_numpy(), table[c].to_numpy())


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_columns_and_frame_write_the_same_table(tmp_path, suffix):
    """A run's columns (the command line's path, no pandas) and its frame give the same file."""
    import pyarrow.parquet as pq

    run = df.simulate(omega=3e-4, noise=1e-8, avalanches=12, seed=3, chains=2)
    assert np.isnan(run.columns["tau_A"]).any()  # the first row of a chain: a missing value to carry
    write_table(tmp_path / f"c{suffix}", run.columns, run.metadata)
    write_table(tmp_path / f"f{suffix}", run.avalanches, run.metadata)
    a, meta_a = read_table(tmp_path / f"c{suffix}")
    b, meta_b = read_table(tmp_path / f"f{suffix}")
    pd.testing.assert_frame_equal(a, b)
    pd.testing.assert_frame_equal(a, run.avalanches)
    assert meta_a == meta_b
    if suffix == ".parquet":  # missing values are Arrow nulls in both, as from_pandas writes them
        ta, tb = pq.read_table(tmp_path / "c.parquet"), pq.read_table(tmp_path / "f.parquet")
        assert ta.schema.types == tb.schema.types
        assert [c.null_count for c in ta.columns] == [c.null_count for c in tb.columns]
        assert ta.column("tau_A").null_count == int(np.isnan(run.columns["tau_A"]).sum())
