"""``drumflow reproduce --quick``: every file, valid figures, the report's table, and the analysis commands' JSON keys."""

import json

import matplotlib.image as mpimg
import pytest

from drumflow.cli import main
from drumflow.reproduce import make_report, reproduce

FIGS = ["fig1", "fig2", "fig3", "fig4", "fig4a", "fig4b", "fig1_loop", "hysteresis_rate", "bifurcation", "flow_curve"]


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro")
    return reproduce(out, quick=True, progress=False)


def test_every_file_written(quick_run):
    out = quick_run.out_dir
    for stem in FIGS:
        png = out / f"{stem}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", stem
        img = mpimg.imread(png)
        assert img.shape[0] > 200 and img.shape[1] > 200
        # not a blank canvas
        assert img[..., :3].std() > 0.05, stem
        assert (out / f"{stem}.pdf").read_bytes()[:5] == b"%PDF-"
    assert (out / "report.md").is_file() and (out / "results.json").is_file()
    assert not list(out.glob("*.tmp"))


def test_results_json(quick_run):
    r = json.loads((quick_run.out_dir / "results.json").read_text())
    for k in (
        "constants",
        "steady",
        "slowdown",
        "hysteresis",
        "stats_fig3",
        "stats_fig4b",
        "options",
        "drumflow_version",
        "fig2",
    ):
        assert k in r
    assert r["options"]["quick"] is True
    # the numbers are the model's: the Hopf point lies below the end of the avalanche cycle, both below omega_r
    assert r["steady"]["omega_hopf"] < r["slowdown"]["omega_c"] < r["constants"]["omega_r"]


def test_report_table(quick_run):
    text = (quick_run.out_dir / "report.md").read_text()
    assert "| quantity | paper | drumflow | note |" in text
    for q in (
        "θ_m",
        "θ_r",
        "ω_+",
        "ω_−",
        "p in τ_D",
        "τ_D tail exponent",
        "flow exponent",
        "⟨τ_A⟩",
        "paper's bound ρ v_r tan θ_r",
        "paper's bound ρ v_m tan θ_m",
        "end of the intermittent regime ω_c",
        "stability change",
    ):
        assert f"| {q}" in text, q
    for fig in ("## Fig. 1", "## Fig. 2", "## Fig. 3", "## Fig. 4"):
        assert fig in text
    assert "n/a" not in text.split("## Fig. 1")[0]  # every table cell has a computed number


def test_report_verdicts_follow_the_numbers(quick_run):
    """The verdicts are computed: flip a number and the sentence changes."""
    r = json.loads((quick_run.out_dir / "results.json").read_text())
    r["slowdown"]["best_law"] = "power_law_fitted"
    text = make_report(r)
    holds = text.split("- Holds:")[1].split("- Does not hold:")[0]
    assert "a power-law divergence of τ_D" in holds


def test_unwritable_out(capsys, tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    code = main(["reproduce", "--quick", "--out", str(f), "-q"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "args, keys",
    [
        (
            ["steady", "--quick"],
            {"omega_hopf", "theta_hopf", "v_hopf", "flow_exponent", "branch_omega", "branch_theta", "branch_v"},
        ),
        (
            ["slowdown", "--quick"],
            {"omega_c", "p_paper_omega_plus", "p_fitted", "omega_plus_fitted", "log_coefficient", "best_law"},
        ),
        (["ramp", "--offsets", "1"], {"omega_plus", "omega_minus", "rate", "noise"}),
        (["stats", "--quick"], {"omega", "noise", "n_avalanches", "tau_A", "tau_B", "tau_C", "tau_D", "tail"}),
    ],
)
def test_analysis_json_keys(capsys, args, keys):
    code = main([*args, "--json"])
    out = capsys.readouterr().out
    assert code == 0
    d = json.loads(out)
    assert keys <= set(d)
    if args[0] == "slowdown":
        assert d["best_law"] in {"power_law_paper", "power_law_fitted", "logarithmic"}
    if args[0] == "stats":
        assert {"mean", "std", "median", "p99"} <= set(d["tau_C"])
        assert {"alpha", "xmin", "R_lognormal", "p_lognormal", "R_exponential", "p_exponential"} <= set(d["tail"])


def test_stats_from_file(capsys, tmp_path):
    p = tmp_path / "t.csv"
    assert (
        main(["simulate", "--omega", "3e-4", "--noise", "1e-8", "-n", "120", "--seed", "3", "--out", str(p), "-q"]) == 0
    )
    capsys.readouterr()
    assert main(["stats", "--from", str(p), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["n_avalanches"] == 120 and d["omega"] == pytest.approx(3e-4) and d["noise"] == pytest.approx(1e-8)
