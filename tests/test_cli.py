"""The command-line contract and every bad-input case (one line on stderr, exit code 2)."""

import json
import math
import subprocess
import sys

import pandas as pd
import pytest

import drumflow as df
from drumflow.cli import main
from drumflow.io import read_table


def run_cli(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_version(capsys):
    code, out, _ = run_cli(capsys, "--version")
    assert code == 0 and df.__version__ in out


def test_help_everywhere(capsys):
    for args in ([], ["--help"], ["constants", "--help"], ["simulate", "--help"]):
        code, out, _ = run_cli(capsys, *args)
        assert code == 0 and "Usage" in out


def test_constants_json(capsys):
    code, out, _ = run_cli(capsys, "constants", "--json")
    d = json.loads(out)
    assert code == 0
    assert set(d) == {"c", "theta_m", "theta_r", "v_r", "v_m", "omega_r", "omega_m"}
    m = df.DrumModel()
    assert d["theta_m"] == pytest.approx(m.theta_m) and d["omega_m"] == pytest.approx(m.omega_m)
    code, out, _ = run_cli(capsys, "constants", "--json", "--alpha", "0.9", "--rho", "2e-3")
    assert json.loads(out)["theta_m"] == pytest.approx(math.atan(0.9))


def test_simulate_json_contract(capsys, tmp_path):
    out_csv = tmp_path / "t.csv"
    code, out, err = run_cli(
        capsys, "simulate", "--omega", "3e-4", "--avalanches", "3", "--json", "--out", out_csv, "--quiet"
    )
    assert code == 0, err
    d = json.loads(out)
    assert {"regime", "n_avalanches", "n_microslips", "avalanches", "summary"} <= set(d)
    assert d["regime"] == "intermittent" and d["n_avalanches"] == 3 and len(d["avalanches"]) == 3
    assert set(d["avalanches"][0]) == set(df.COLUMNS)
    assert d["avalanches"][0]["tau_A"] is None  # the first loading did not start from a stop
    assert set(d["summary"]) == set(df.PHASES) and {"mean", "std"} <= set(d["summary"]["tau_C"])
    meta = d["metadata"]
    assert meta["drumflow_version"] == df.__version__ and meta["model"]["rho"] == 1e-3 and "seed" in meta
    table, tmeta = read_table(out_csv)
    assert list(table.columns) == list(df.COLUMNS) and len(table) == 3
    assert table["tau_C"].iloc[1] == pytest.approx(d["avalanches"][1]["tau_C"], rel=1e-15)
    assert tmeta["drumflow_version"] == df.__version__


def test_simulate_noise_parquet(capsys, tmp_path):
    p = tmp_path / "t.parquet"
    code, out, err = run_cli(
        capsys, "simulate", "--omega", "3e-4", "--noise", "1e-8", "-n", "5", "--seed", "4", "--dt", "0.05", "--out", p
    )
    assert code == 0, err
    assert "tau_A" in out and "heun" in out
    table, meta = read_table(p)
    assert len(table) == 5 and meta["dt"] == 0.05 and meta["noise"] == 1e-8 and meta["seed_int"] == 4


def test_simulate_ramp_and_samples(capsys, tmp_path):
    s = tmp_path / "s.csv"
    code, out, err = run_cli(
        capsys,
        "simulate",
        "--omega",
        "3e-4",
        "--rate",
        "1e-8",
        "--omega-stop",
        "3.2e-4",
        "--sample-every",
        "5",
        "--samples-out",
        s,
        "--json",
    )
    assert code == 0, err
    d = json.loads(out)
    samples = pd.read_csv(s)
    assert samples["omega"].iloc[0] == pytest.approx(3e-4) and samples["omega"].iloc[-1] == pytest.approx(3.2e-4)
    assert d["n_avalanches"] >= 2


def test_continuous_regime(capsys):
    code, out, _ = run_cli(capsys, "simulate", "--omega", "5e-4", "-n", "3", "--max-slip", "3000", "--json")
    d = json.loads(out)
    assert code == 0 and d["regime"] == "continuous" and d["n_avalanches"] == 0


@pytest.mark.parametrize(
    "args, words",
    [
        (["simulate", "--omega", "-1e-4", "-n", "3"], ["omega", ">= 0"]),
        (["simulate", "--omega", "nan", "-n", "3"], ["omega", "finite"]),
        (["simulate", "--omega", "3e-4", "-n", "3", "--alpha", "-1"], ["alpha", "> 0"]),
        (["simulate", "--omega", "3e-4", "-n", "3", "--rho", "inf"], ["rho", "finite"]),
        (["constants", "--beta", "4"], ["c = ", "no intermittent regime"]),
        (["simulate", "--omega", "3e-4", "-n", "3", "--noise", "-1e-8"], ["noise", ">= 0"]),
        (["simulate", "--omega", "3e-4", "-n", "3", "--noise", "1e-8", "--dt", "0"], ["dt", "> 0"]),
        (["simulate", "--omega", "3e-4", "-n", "3", "--noise", "1e-8", "--dt", "3"], ["dt", "stable"]),
        (["simulate", "--omega", "3e-4", "-n", "0"], ["avalanches", ">= 1"]),
        (["simulate", "--omega", "3e-4", "-n", "3", "--out", "table.xlsx"], ["format", ".csv or .parquet"]),
        (["simulate", "--omega", "3e-4", "-n", "3", "--out", "/no/such/dir/t.csv"], ["does not exist"]),
        (["simulate", "--omega", "3e-4"], ["--avalanches"]),
        (["simulate", "--omega", "abc", "-n", "3"], ["--omega", "abc"]),
        (["simulate", "--omega", "3e-4", "-n", "3", "--rate", "1e-9"], ["--omega-stop"]),
        (["simulate", "--nonsense"], ["--nonsense"]),
    ],
)
def test_bad_input(capsys, args, words):
    code, out, err = run_cli(capsys, *args)
    assert code == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    for w in words:
        assert w in lines[0]
    assert "Traceback" not in err


def test_failed_write_leaves_nothing(capsys, tmp_path, monkeypatch):
    """A write that fails half-way (disk full, say) leaves no file and exits 2 with one line."""

    def boom(self, path, *a, **k):
        with open(path, "w") as fh:
            fh.write("t_B,tau")  # half a file, then the disk fills up
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(pd.DataFrame, "to_csv", boom)
    code, out, err = run_cli(capsys, "simulate", "--omega", "3e-4", "-n", "2", "--out", tmp_path / "t.csv")
    assert code == 2 and "No space left" in err and len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_output_path_is_a_file_parent(capsys, tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    code, _, err = run_cli(capsys, "simulate", "--omega", "3e-4", "-n", "2", "--out", f / "t.csv")
    assert code == 2 and "does not exist" in err


def test_entry_point_subprocess():
    r = subprocess.run(
        [sys.executable, "-m", "drumflow", "simulate", "--omega", "-1", "-n", "1"], capture_output=True, text=True
    )
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
