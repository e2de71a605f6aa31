"""``drumflow reproduce --quick``: every file, valid figures, the report's table, and the analysis commands' JSON (keys and values)."""

import json
import re

import matplotlib.image as mpimg
import numpy as np
import pytest

from drumflow.cli import main
from drumflow.model import DrumModel
from drumflow.reproduce import make_report, reproduce

FIGS = ["fig1", "fig2", "fig3", "fig4a", "fig4b", "fig1_loop", "hysteresis_rate", "bifurcation", "flow_curve"]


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
    # the slow end, far below: the kernel's bisection within 1 % of the normal form's leading order
    low = r["slowdown"]
    assert 0 < low["omega_creep"] < 0.05 * low["omega_c"]
    assert abs(low["omega_creep"] / low["omega_creep_estimate"] - 1) < 1e-2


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
        "slow-drive end of the intermittent regime ω_creep",
        "stability change",
    ):
        assert f"| {q}" in text, q
    for fig in ("## Fig. 1", "## Fig. 2", "## Fig. 3", "## Fig. 4"):
        assert fig in text
    assert "n/a" not in text.split("## Fig. 1")[0]  # every table cell has a computed number


def test_report_verdicts_follow_the_numbers(quick_run):
    """The verdicts are computed: flip a number and the sentence changes."""
    r = json.loads((quick_run.out_dir / "results.json").read_text())
    # the report names the best law by the AICs it prints: make the near-end power law the lowest
    r["slowdown"]["aic_power_law_fitted"] = min(r["slowdown"][f"aic_{k}"] for k in ("canard", "logarithmic")) - 10.0
    text = make_report(r)
    holds = text.split("- Holds:")[1].split("- Does not hold:")[0]
    assert "a power-law divergence of τ_D" in holds
    assert "the best law is the **near-end power law** law" in text


def test_report_names_the_law_with_the_lowest_aic(quick_run):
    """The best law is the one with the lowest of the AICs the report prints, the canard law included."""
    r = json.loads((quick_run.out_dir / "results.json").read_text())
    sl = r["slowdown"]
    for law, name in (("canard", "canard"), ("logarithmic", "logarithmic")):
        others = [sl[f"aic_{k}"] for k in ("canard", "logarithmic", "power_law_fitted", "power_law_paper") if k != law]
        q = json.loads(json.dumps(r))
        q["slowdown"][f"aic_{law}"] = min(others) - 1.0
        text = make_report(q)
        assert f"the best law is the **{name}** law" in text, law
        assert f"smaller is better) as {name} " in text and f"the best is the **{name}** law" in text, law
        fails = text.split("- Does not hold:")[1]
        assert f"prefer the {name} law (lowest AIC" in fails


def test_p_values_are_not_exponents(quick_run):
    """p is the exponent; a p-value is written P, and one that underflowed is printed as a bound, never "= 0"."""
    r = json.loads((quick_run.out_dir / "results.json").read_text())
    r["stats_fig4b"]["tail"]["p_exponential"] = 0.0
    text = make_report(r).split("## Symbols")[0]
    assert "P < 1e-16" in text
    assert not re.search(r"\bP = 0(?![.\d])", text) and not re.search(r"\bp = 0(?![.\d])", text)
    assert "(p = " not in text and "p < 0." not in text  # p-values are not written p
    # the exponent keeps its symbol
    assert f"p = {r['paper']['p']}" in text


def test_omega_minus_compared_within_the_solver_sensitivity(quick_run):
    r = json.loads((quick_run.out_dir / "results.json").read_text())
    tol = r["derived"]["tolerance_omega_minus"]
    assert tol["spread"] == pytest.approx(tol["max"] - tol["min"]) and tol["spread"] > 0
    cell = _table_rows((quick_run.out_dir / "report.md").read_text())["ω_− (D0 = 0)"]
    inside = abs(r["hysteresis"]["paper"]["residual_minus"]) <= tol["spread"]
    assert ("within the solver sensitivity" in cell) == inside
    assert ("outside the solver sensitivity" in cell) == (not inside)
    # a residual far beyond the sensitivity is reported as no agreement
    r["hysteresis"]["paper"]["residual_minus"] = 10 * tol["spread"]
    assert "outside the solver sensitivity" in _table_rows(make_report(r))["ω_− (D0 = 0)"]


def test_loop_widths_are_a_table(quick_run):
    text = (quick_run.out_dir / "report.md").read_text()
    fig1 = text.split("## Fig. 1")[1].split("## Fig. 2")[0]
    head = "| rate | D0 | ω_+ − ω_− (first events) | ω_+^f − ω_−^f (time stuck) | ramps with a transition |"
    assert head in fig1
    lines = fig1.splitlines()
    i = lines.index(head)
    assert lines[i - 1] == "" and lines[i + 1] == "|---|---|---|---|---|"
    rows = []
    for line in lines[i + 2 :]:
        if not line.startswith("|"):
            assert line == ""  # a blank line ends the table
            break
        rows.append(line)
    summ = json.loads((quick_run.out_dir / "results.json").read_text())["hysteresis"]["summary"]
    assert rows and len(rows) <= len(summ) and all(len(x.split(" | ")) == 5 for x in rows), rows
    assert " | rate " not in fig1  # no longer one paragraph joined by bars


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
            {
                "omega_c",
                "omega_creep",
                "p_paper_omega_plus",
                "p_fitted",
                "omega_plus_fitted",
                "log_coefficient",
                "best_law",
            },
        ),
        (["ramp", "--offsets", "1"], {"omega_plus", "omega_minus", "rate", "noise"}),
        (["stats", "--quick"], {"omega", "noise", "n_avalanches", "tau_A", "tau_B", "tau_C", "tau_D", "tail"}),
    ],
)
def test_analysis_json_keys(capsys, args, keys):
    """Each analysis command's JSON has its keys, and their values hold what the model says of them."""
    code = main([*args, "--json"])
    out = capsys.readouterr().out
    assert code == 0
    d = json.loads(out)
    assert keys <= set(d)
    _JSON_VALUES[args[0]](d)


def _steady_values(d: dict) -> None:
    # the Hopf point and every branch point are steady states of Eq. 5: v = omega / (rho tan theta)
    # and sin(theta) = F(theta, v), with F from the model
    m = DrumModel()
    w = np.array([d["omega_hopf"], *d["branch_omega"]])
    th = np.array([d["theta_hopf"], *d["branch_theta"]])
    v = np.array([d["v_hopf"], *d["branch_v"]])
    np.testing.assert_allclose(v, w / (m.rho * np.tan(th)), rtol=1e-9)
    np.testing.assert_allclose(np.sin(th), [m.friction(a, b) for a, b in zip(th, v, strict=True)], atol=1e-10)
    # the subcritical Hopf point lies below the end of stick-slip, itself below the paper's omega_r
    assert d["omega_r"] == pytest.approx(m.omega_r, rel=1e-15)
    assert d["omega_hopf"] < d["omega_cycle_end"] < m.omega_r
    assert d["coexistence_width"] == pytest.approx(d["omega_cycle_end"] - d["omega_hopf"], rel=1e-12)
    assert d["flow_exponent"] == pytest.approx(0.5, abs=0.01)  # v* ~ omega^(1/2) in fast flow


def _slowdown_values(d: dict) -> None:
    from drumflow.analysis.slowdown import omega_c

    assert d["best_law"] in {"power_law_paper", "power_law_fitted", "logarithmic"}
    assert 0 < d["omega_creep"] < d["omega_c"]
    assert d["omega_c"] == pytest.approx(omega_c().omega_c, rel=1e-12)  # the one omega_c


def _ramp_values(d: dict) -> None:
    # a linear ramp up from omega_low and back down from omega_high: omega(t) in closed form
    lo, hi, rate = d["omega_low"], d["omega_high"], d["rate"]
    assert d["t_turn"] == pytest.approx((hi - lo) / rate, rel=1e-12)
    assert d["omega_plus"] == pytest.approx(lo + rate * d["t_plus"], rel=1e-12)
    assert d["omega_minus"] == pytest.approx(hi - rate * (d["t_minus"] - d["t_turn"]), rel=1e-12)
    # hysteresis without noise: the flow starts on the way up above where it stops on the way down
    assert lo < d["omega_minus"] < d["omega_plus"] < hi and d["t_plus"] < d["t_turn"] < d["t_minus"]
    assert d["noise"] == 0.0 and d["became_continuous"] and d["stopped"]


def _stats_values(d: dict) -> None:
    m, w = DrumModel(), d["omega"]
    det = d["deterministic"]
    # the noise-free loading is exactly (theta_m - theta_A) / omega; the paper's, from theta_r
    assert det["tau_A"] == pytest.approx((m.theta_m - det["theta_A"]) / w, rel=1e-9)
    assert d["tau_A_check"]["paper"] == pytest.approx((m.theta_m - m.theta_r) / w, rel=1e-12)
    assert d["tau_A"]["n"] == d["n_avalanches"] - 1  # the first loading did not start from a stop
    for name in ("tau_A", "tau_B", "tau_C", "tau_D"):
        s = d[name]
        assert s["min"] <= s["median"] <= s["p99"] <= s["max"] and s["std"] > 0
        # weak noise: the mean stays within a few standard errors of the noise-free cycle
        assert abs(s["mean"] - det[name]) < 5 * s["sem"] + 1e-3 * det[name]
    assert d["tail"]["alpha"] > 1 and d["tau_D"]["min"] <= d["tail"]["xmin"] <= d["tau_D"]["max"]
    assert 0 <= d["tail"]["p_lognormal"] <= 1 and 0 <= d["tail"]["p_exponential"] <= 1


_JSON_VALUES = {"steady": _steady_values, "slowdown": _slowdown_values, "ramp": _ramp_values, "stats": _stats_values}


def test_stats_from_file(capsys, tmp_path):
    p = tmp_path / "t.csv"
    assert (
        main(["simulate", "--omega", "3e-4", "--noise", "1e-8", "-n", "120", "--seed", "3", "--out", str(p), "-q"]) == 0
    )
    capsys.readouterr()
    assert main(["stats", "--from", str(p), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["n_avalanches"] == 120 and d["omega"] == pytest.approx(3e-4) and d["noise"] == pytest.approx(1e-8)


# ------------------------------------------------------------------ every number of the table has its source
_NUM = re.compile(r"(?<![\w^.])[−-]?\d+(?:\.\d+)?(?:e[−+-]?\d+)?")
#: numbers that are part of a symbol or formula, not values
_SYMBOLIC = ("1 + 1/p", "2√c − 1", "→ 1/2", "rate → 0", "D0 = 0", "offset 0", "P < 1e-16")


def _number(text: str) -> float:
    return float(text.replace("−", "-"))


def _resolve(r, path):
    for k in path:
        r = r[k]
    return r


def _table_rows(text: str) -> dict:
    rows = {}
    for line in text.split("## Fig. 1")[0].splitlines():
        if line.startswith("| ") and not line.startswith("| quantity") and not line.startswith("|---"):
            cells = [c.strip() for c in line.strip("|").split(" | ")]
            rows[cells[0]] = " | ".join(cells[1:])
    return rows


def test_every_table_number_equals_its_source(quick_run):
    """Parse report.md's table; each number is the value at its results.json path, to its printed digits."""
    from drumflow.report.markdown import TABLE_ORDER, table_sources

    r = json.loads((quick_run.out_dir / "results.json").read_text())
    text = (quick_run.out_dir / "report.md").read_text()
    rows = _table_rows(text)
    sources = table_sources(r)
    assert len(sources) == len(rows) == 13
    assert list(sources) == list(TABLE_ORDER)  # every row of the layout is a stage's, in the layout's order
    for label, items in sources.items():
        (key,) = [k for k in rows if k.startswith(label)]
        cell = rows[key]
        for it in items:
            i = cell.find(it["text"])  # recorded in computation order, not print order
            assert i >= 0, (label, it, cell)
            printed = _number(_NUM.search(it["text"]).group(0))
            value = _resolve(r, it["path"]) * it["scale"]
            # the printed number is the value rounded to its last printed digit
            digits = _NUM.search(it["text"]).group(0).replace("−", "-")
            mant = digits.split("e")[0]
            last = len(mant.split(".")[1]) if "." in mant else 0
            exp = int(digits.split("e")[1]) if "e" in digits else 0
            assert abs(printed - value) <= 0.5001 * 10.0 ** (exp - last) + 1e-300, (label, it, value)
            cell = cell[:i] + " " * len(it["text"]) + cell[i + len(it["text"]) :]
        for s in _SYMBOLIC:
            cell = cell.replace(s, "")
        left = [m.group(0) for m in _NUM.finditer(cell)]
        assert not left, (label, left, cell)  # no number without a source


def test_report_defines_its_symbols_and_one_notation(quick_run):
    from drumflow.report.markdown import GLOSSARY

    text = (quick_run.out_dir / "report.md").read_text()
    body, symbols = text.split("## Symbols")
    assert "tau_" not in body and "omega_" not in body.replace("omega_plus", "").replace("omega_minus", "")
    for term in ("canard", "ω_c", "ω_creep", "ω_H", "x_min", "KS", "AIC", "nested LR", "s.e.m.", "start offset"):
        assert term in body and any(term in k for k in GLOSSARY), term
    for sym in ("Λ", "λ_n", "T0"):
        assert sym not in body  # used only where defined
    for k in GLOSSARY:
        assert f"- {k}:" in symbols
    # every AIC is given with its number of points
    for m in re.finditer(r"AIC", body):
        assert "n = " in body[m.start() : m.start() + 200], body[m.start() : m.start() + 200]


def test_omega_plus_named_by_its_source(quick_run):
    r = json.loads((quick_run.out_dir / "results.json").read_text())
    h = r["hysteresis"]
    assert "omega_plus" not in h and "omega_minus" not in h  # the ambiguous names are gone
    assert h["omega_plus_offset0"] == h["fig1"]["omega_plus"]
    d = [x for x in h["sweep"] if x["noise"] == 0.0 and x["rate"] == h["fig1"]["rate"]]
    assert len(d) == h["n_offsets"]
    assert h["omega_plus_offsets_mean"] == pytest.approx(sum(x["omega_plus"] for x in d) / len(d), rel=1e-12)
    assert "p_fitted" not in r["slowdown"] and {"near_end_p", "window_p_fitted", "fit_names"} <= set(r["slowdown"])


def test_one_omega_c_everywhere(quick_run):
    """steady, hysteresis and slowdown report the same omega_c, printed with the digits its uncertainty allows."""
    r = json.loads((quick_run.out_dir / "results.json").read_text())
    wc, u = r["slowdown"]["omega_c"], r["slowdown"]["omega_c_uncertainty"]
    assert 0 < u < 1e-15
    assert r["steady"]["omega_cycle_end"] == wc
    assert sum(r["hysteresis"]["omega_c"]) / 2 == pytest.approx(wc, abs=u)
    from drumflow.report.numbers import format_value

    text = (quick_run.out_dir / "report.md").read_text()
    assert format_value(wc, u) in text
    # every "ω_c = <number>" of the report prints that one value with those digits
    printed = re.findall(r"ω_c = ([0-9.]+e[-+]?[0-9]+)", text)
    assert printed and set(printed) == {format_value(wc, u)}, printed


def test_noise_conclusion_follows_the_widths(quick_run):
    r = json.loads((quick_run.out_dir / "results.json").read_text())
    r["hysteresis"]["noise_effect"]["overall"] = "mixed"
    assert "holds only in part" in make_report(r)
    text = (quick_run.out_dir / "report.md").read_text()
    assert "None" not in text.split("## Symbols")[0]
