"""The rest map, its cycles and basins, and the symmetric cycle's multiplier (drumflow.spatial.attractors)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import drumflow as df
from drumflow.cli import main
from drumflow.model import ParameterError
from drumflow.spatial import SpatialModel, simulate_spatial
from drumflow.spatial.attractors import (
    detect_period,
    mirror,
    orbit,
    rest_map,
    survey_attractors,
    symmetric_stability,
)

W = 3e-4


# ---------------------------------------------------------------- the period of a sequence
def test_detect_period_finds_the_smallest_period_of_synthetic_cycles():
    rng = np.random.default_rng(3)
    cycle = rng.uniform(0.6, 0.8, (5, 3))
    seq = np.concatenate([rng.uniform(0.6, 0.8, (7, 3)), np.tile(cycle, (12, 1))])
    seq_noisy = seq + 1e-9 * rng.standard_normal(seq.shape)
    assert detect_period(seq, max_period=8) == 5
    assert detect_period(seq_noisy, tol=1e-7, max_period=8) == 5
    assert detect_period(seq_noisy, tol=1e-10, max_period=8) == 0  # the noise is above this tolerance
    assert detect_period(seq, max_period=4) == 0  # period 5 is not looked for
    fixed = np.tile([[0.7, 0.65]], (40, 1))
    assert detect_period(fixed) == 1
    # period 4 whose halves differ by 1e-5 only: not period 2
    c4 = np.array([[0.7], [0.6], [0.7 + 1e-5], [0.6]])
    assert detect_period(np.tile(c4, (10, 1)), max_period=6) == 4
    assert detect_period(rng.uniform(size=(60, 2)), max_period=8) == 0


def test_detect_period_refuses_short_or_bad_input():
    with pytest.raises(ParameterError, match="K >= window"):
        detect_period(np.zeros((5, 2)), max_period=4)
    with pytest.raises(ParameterError, match="tol"):
        detect_period(np.zeros((40, 2)), tol=0.0)
    with pytest.raises(ParameterError, match="window"):
        detect_period(np.zeros((40, 2)), max_period=4, window=3)


# ---------------------------------------------------------------- the rest map
def test_iterating_the_rest_map_is_one_continuous_run():
    sp = SpatialModel(cells=4)
    th0 = np.random.default_rng(5).uniform(sp.model.theta_r, sp.model.theta_m, sp.interfaces)
    orb = orbit(sp, W, th0, 8)
    run = simulate_spatial(sp, omega=W, avalanches=8, theta0=th0, rtol=1e-12, atol=1e-14)
    tab = run.avalanches
    np.testing.assert_allclose([r["size"] for r in orb.rows], tab["size"], rtol=1e-7)
    np.testing.assert_allclose([r["duration"] for r in orb.rows], tab["duration"], rtol=1e-7)
    assert [int(r["j_B"]) for r in orb.rows] == tab["j_B"].astype(int).tolist()
    np.testing.assert_allclose(orb.states[-1], run.theta_final, atol=1e-8)


def test_two_cells_have_one_cycle_the_mean_field_models():
    """N = 2 is the paper's model: every start ends on its one cycle, whose stop angle the 0-D solver gives."""
    sp = SpatialModel(cells=2)
    survey = survey_attractors(sp, W, perturbed=2, random=4, transient=20, max_period=3, seed=2)
    assert survey.unresolved == 0
    assert len(survey.attractors) == 1
    att = survey.attractors[0]
    assert att.period == 1 and att.basin == 7 and att.symmetric
    ref = df.simulate(omega=W, noise=0.0, avalanches=4, rtol=1e-12, atol=1e-14).avalanches
    assert att.states[0, 0] == pytest.approx(float(ref["theta_A"].iloc[-1]), abs=1e-8)
    assert att.durations[0] == pytest.approx(float((ref["tau_B"] + ref["tau_C"] + ref["tau_D"]).iloc[-1]), rel=1e-6)


def test_the_mirror_image_of_a_cycle_is_a_cycle_and_is_listed():
    sp = SpatialModel(cells=3)
    survey = survey_attractors(sp, W, perturbed=2, random=6, transient=60, max_period=4, seed=1)
    asym = [(i, a) for i, a in enumerate(survey.attractors) if not a.self_mirror]
    assert asym, "N = 3 at omega = 3e-4 has asymmetric cycles"
    for i, att in asym:
        twin = survey.attractors[att.mirror_of]
        assert twin.mirror_of == i
        # the twin's states are the mirror images of this cycle's, as sets
        d = np.abs(mirror(att.states)[:, None, :] - twin.states[None, :, :]).max(axis=2)
        assert np.all(d.min(axis=1) < 1e-5)
        # and the mirror image of a state is mapped onto the mirror image of its successor
        nxt, _ = rest_map(sp, W, mirror(att.states[0]))
        assert np.max(np.abs(nxt - mirror(att.states[1 % att.period]))) < 1e-6


def test_basins_count_every_start_and_have_wilson_intervals():
    sp = SpatialModel(cells=4)
    survey = survey_attractors(sp, W, perturbed=3, random=5, transient=80, max_period=6, seed=4)
    b = survey.basins()
    assert sum(x["starts"] for x in b) + survey.unresolved == len(survey.assignment) == 9
    for x in b:
        lo, hi = x["ci"]
        assert 0.0 <= lo <= x["fraction"] <= hi <= 1.0
    d = json.loads(json.dumps(survey.to_dict()))
    assert d["cells"] == 4 and len(d["attractors"]) == len(survey.attractors)


# ---------------------------------------------------------------- the symmetric cycle
def test_symmetric_cycle_multiplier_is_that_of_the_linearised_map():
    """The growth over many avalanches equals the one-step central difference of the rest map along the tilt."""
    sp = SpatialModel(cells=3)
    res = symmetric_stability(sp, W, transient=40, max_period=4)
    res2 = symmetric_stability(sp, W, eps=1e-11, transient=40, max_period=4)
    assert res.period == 1
    assert res.multiplier == pytest.approx(res2.multiplier, rel=1e-2)
    base = orbit(sp, W, np.full(2, sp.model.theta_r), 40, symmetric=True).states[-1]
    a = np.array([-1.0, 1.0])
    d = 1e-7
    up, _ = rest_map(sp, W, base + d * a)
    dn, _ = rest_map(sp, W, base - d * a)
    slope = ((up - mirror(up)) / 2 - (dn - mirror(dn)) / 2)[1] / (2 * d)
    assert abs(slope) == pytest.approx(res.multiplier, rel=2e-2)
    assert not res.stable  # 2.8 per avalanche at N = 3


def test_symmetric_stability_refuses_what_has_no_antisymmetric_direction():
    with pytest.raises(ParameterError, match="one interface"):
        symmetric_stability(SpatialModel(cells=2), W)
    with pytest.raises(ParameterError, match="mirror symmetry"):
        symmetric_stability(SpatialModel(cells=3, theta_m_spread=0.01), W)
    with pytest.raises(ParameterError, match="eps"):
        symmetric_stability(SpatialModel(cells=3), W, eps=1e-3)


def test_survey_refuses_bad_settings():
    sp = SpatialModel(cells=3)
    with pytest.raises(ParameterError, match="omega"):
        survey_attractors(sp, -1.0)
    with pytest.raises(ParameterError, match="no starts"):
        survey_attractors(sp, W, flat=False, perturbed=0, random=0)
    with pytest.raises(ParameterError, match="spatial must be"):
        survey_attractors("drum", W)


# ---------------------------------------------------------------- the command
def run_cli(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_attractors_prints_cycles_and_json(capsys, tmp_path):
    code, out, _ = run_cli(
        capsys, "spatial", "attractors", "--cells", 3, "--omega", 3e-4, "--random", 3, "--perturbed", 1,
        "--transient", 40, "--max-period", 3, "--json",
    )  # fmt: skip
    assert code == 0, out
    d = json.loads(out)
    assert d["survey"]["cells"] == 3 and d["symmetric_cycle"]["multiplier"] > 1
    fig = tmp_path / "a.png"
    code, out, _ = run_cli(
        capsys, "spatial", "attractors", "--cells", 3, "--omega", 3e-4, "--random", 2, "--perturbed", 0,
        "--transient", 30, "--max-period", 3, "--no-stability", "--figure", fig,
    )  # fmt: skip
    assert code == 0, out
    assert "period 1" in out and fig.stat().st_size > 1000


@pytest.mark.parametrize(
    "args, word",
    [
        (["--omega", "-1"], "omega"),
        (["--omega", "3e-4", "--transient", "-2"], "transient"),
        (["--omega", "3e-4", "--max-period", "0"], "max-period"),
        (["--omega", "3e-4", "--cells", "1"], "cells"),
    ],
)
def test_cli_attractors_refuses_bad_input_in_one_line(capsys, args, word):
    code, out, err = run_cli(capsys, "spatial", "attractors", *args)
    assert code == 2 and out == ""
    lines = [ln for ln in err.strip().splitlines() if ln]
    assert len(lines) == 1 and word in lines[0], err


def test_starts_that_run_into_continuous_flow_form_their_own_basin():
    """Above the 0-D omega_c = 4.7412e-4 the avalanche of N = 2 never stops: continuous flow is the attractor."""
    survey = survey_attractors(SpatialModel(cells=2), 5e-4, perturbed=1, random=3, transient=10, max_period=2)
    assert len(survey.attractors) == 1
    flow = survey.attractors[0]
    assert flow.continuous and flow.period == 0 and flow.basin == 5
    assert survey.basins()[0]["fraction"] == 1.0
    with pytest.raises(ParameterError, match="does not stop"):
        rest_map(SpatialModel(cells=2), 5e-4, [0.7])
