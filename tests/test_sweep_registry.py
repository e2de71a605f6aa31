"""Adding a sweep measurement: a recipe, and the checks that every registered one passes.

A sweep measurement is one module that defines ``MEASUREMENT``, a
:class:`drumflow.sweep.Measurement`, named in an analysis's ``measurements`` in
``src/drumflow/registry.py``; the module's last name is the measurement's name. Nothing else
is edited: ``drumflow sweep -m`` lists the name, :func:`drumflow.sweep.make_config` checks its
options, the sweep's tasks run it, the store writes its variables (types and fill values from
its :class:`drumflow.sweep.measurements.Variable`), :func:`drumflow.plotting.sweep.plot_sweep`
draws the figure its ``plot`` names.

The recipe, for a measurement of the package:

1. Write ``src/drumflow/sweep/measurements/NAME.py`` defining ``MEASUREMENT`` (the toy below,
   ``loading``, is such a module, kept in this file).
2. Add ``"drumflow.sweep.measurements.NAME"`` to its analysis's ``measurements`` in
   :data:`drumflow.registry.ANALYSES` (the toy is added by the ``toy`` fixture instead).
3. :func:`test_registered_measurement_module` then checks it; the toy's tests show what a
   sweep of it gives.
"""

from __future__ import annotations

import importlib
import logging
import math
import subprocess
import sys
import types
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pytest

from drumflow import DrumModel, ParameterError, registry
from drumflow.model import check_finite
from drumflow.plotting.sweep import plot_sweep
from drumflow.registry import Analysis
from drumflow.sweep import load_sweep, make_config, run_sweep
from drumflow.sweep.grid import MODEL_DIMS, chunk_seed
from drumflow.sweep.measurements import MEASUREMENTS, Measurement, Variable, get_measurement, model_of
from drumflow.sweep.store import assemble

# ============================================================ step 1: the measurement's module
# What ``toy_plugin/loading.py`` holds: at each (omega, D0) the loading time
# ``scale * (theta_m - theta_r) / omega`` of the point's model, whether the drive is fast
# (a code, stored as int8), and one seeded uniform number per chunk (to follow chunks and seeds).

TOY_MODULE = "toy_plugin.loading"  # its last name, "loading", is the measurement's name
FAST = 4e-4  # omega from which the toy calls a drive fast


def _check(opts: dict[str, Any], given: frozenset[str]) -> dict[str, Any]:
    """The options, defaults filled in (``given``: those the caller set), checked."""
    opts["scale"] = check_finite("scale", opts["scale"], positive=True)
    return opts


def _run(coords, chunk: int, n_chunks: int, seed: np.random.SeedSequence, chunk_size: int, opts) -> dict:
    """One chunk at one point (one Dask task): JSON-ready values."""
    model = model_of(coords, opts)
    omega = float(coords["omega"])
    return {
        "t_load": opts["scale"] * (model.theta_m - model.theta_r) / omega,
        "fast": int(omega >= FAST),
        "u": float(np.random.default_rng(seed).random()),
    }


def _merge(chunks: Sequence[dict], opts) -> dict:
    """The chunks of one point, in chunk order: one value per variable."""
    return {
        "t_load": chunks[0]["t_load"],
        "fast": chunks[0]["fast"],
        "u_mean": math.fsum(c["u"] for c in chunks) / len(chunks),
        "n_chunks": float(len(chunks)),
    }


def _variables(opts: Mapping[str, Any]) -> dict[str, Variable]:
    """The data variables (after the grid's dimensions), their attributes and stored types."""
    return {
        "t_load": Variable(attrs={"long_name": "loading time (theta_m - theta_r) / omega", "units": "sqrt(d/g)"}),
        "fast": Variable(
            attrs={"long_name": "1 where omega >= 4e-4 (-1: not computed)", "flag_meanings": "slow fast"},
            dtype="int8",
            fill=-1,
        ),
        "u_mean": Variable(attrs={"long_name": "mean of one seeded uniform number per chunk"}),
        "n_chunks": Variable(attrs={"long_name": "chunks"}),
    }


def plot_loading(ds):
    """The measurement's figure: the loading time against omega, one line per noise."""
    from matplotlib.figure import Figure  # here, not at the top: the workers never import matplotlib

    fig = Figure(figsize=(5, 3.5))
    ax = fig.add_subplot()
    t = ds["t_load"].transpose("noise", "omega")
    for d0, row in zip(ds["noise"].values, t.values, strict=True):
        ax.plot(ds["omega"].values, row, "o-", label=f"D0 = {d0:g}")
    ax.set(xlabel="omega", ylabel="loading time", title="toy: loading time")
    ax.legend()
    return fig


MEASUREMENT = Measurement(
    name="loading",
    uses=(*MODEL_DIMS, "noise", "omega", "replicate"),  # the grid dimensions it reads
    needs=("omega",),  # those that must have a value
    chunk_size=1,
    chunk_unit="(one evaluation)",
    chunks=3,
    deterministic_one_chunk=True,  # a noise-free point runs one chunk
    defaults={"scale": 1.0},
    run=_run,
    merge=_merge,
    variables=_variables,
    plot=f"{TOY_MODULE}:plot_loading",  # resolved only when plotting
    check=_check,
)


# ============================================================ step 2: its registration
@pytest.fixture
def toy(monkeypatch):
    """The toy registered for one test: its module importable, one more analysis in the registry.

    For a measurement of the package this is the line in ``src/drumflow/registry.py``; here the
    module lives in this file, and both are undone after the test.
    """
    module = types.ModuleType(TOY_MODULE)
    module.MEASUREMENT = MEASUREMENT
    module.plot_loading = plot_loading
    monkeypatch.setitem(sys.modules, TOY_MODULE, module)
    analysis = Analysis("toy", measurements=(TOY_MODULE,))  # the loading time at each grid point
    monkeypatch.setattr(registry, "ANALYSES", (*registry.ANALYSES, analysis))
    return module


@pytest.fixture(scope="module")
def client():
    """An in-process Dask cluster (threads): its workers see this process's registry and modules."""
    from distributed import Client, LocalCluster

    cluster = LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0", silence_logs=logging.ERROR
    )
    c = Client(cluster, set_as_default=False)
    yield c
    c.close()
    cluster.close()


# ============================================================ step 3: the checks
@pytest.mark.parametrize("module", registry.measurement_modules())
def test_registered_measurement_module(module):
    """Every registered module defines MEASUREMENT under its last name, with a figure and valid defaults."""
    m = importlib.import_module(module).MEASUREMENT
    name = module.rsplit(".", 1)[-1]
    assert isinstance(m, Measurement) and m.name == name
    assert MEASUREMENTS[name] is m and get_measurement(name) is m
    assert callable(registry.resolve(m.plot))
    opts = m.check_options(None)  # the defaults pass its own check
    assert set(opts) == set(m.defaults)
    extra = {dim for dim, _, _ in m.coords(opts).values()}
    for var in m.variables(opts).values():
        assert isinstance(var, Variable) and set(var.dims) <= extra  # each dimension has its coordinate
        stored = np.full((), var.fill, dtype=var.dtype)  # the fill fits the stored type
        assert stored == var.fill or (np.isnan(stored) and math.isnan(var.fill))
    assert set(m.needs) <= set(m.uses)


def test_measurements_do_not_import_plotting():
    """Resolving every measurement (what a worker does) loads no matplotlib: the figures are named, not imported."""
    code = (
        "import sys\n"
        "from drumflow import registry\n"
        "from drumflow.sweep.measurements import get_measurement\n"
        "for n in registry.measurement_names(): get_measurement(n).variables(get_measurement(n).check_options(None))\n"
        "print('matplotlib' in sys.modules)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "False"


def test_registered_toy_is_known_and_checked(toy):
    assert "loading" in registry.measurement_names()
    assert get_measurement("loading") is toy.MEASUREMENT  # read from the registry when called
    assert "loading" not in MEASUREMENTS  # the package's own, as registered at import
    with pytest.raises(ParameterError, match=r"scale = -1.0 must be > 0"):
        make_config("loading", {"omega": "3e-4"}, options={"scale": -1.0})
    with pytest.raises(ParameterError, match=r"option 'dt' is not used by the 'loading' measurement"):
        make_config("loading", {"omega": "3e-4"}, options={"dt": 0.1})
    with pytest.raises(ParameterError, match=r"--rate is not used by the 'loading' measurement"):
        make_config("loading", {"omega": "3e-4", "rate": "1e-8"})


def test_unregistered_toy_is_unknown():
    with pytest.raises(ParameterError, match=r"measurement 'loading' is unknown; use one of .*stats"):
        get_measurement("loading")


def test_module_must_define_its_measurement_under_its_name(toy, monkeypatch):
    """A module registered as ``...wrong`` whose MEASUREMENT is named otherwise is refused, naming both."""
    wrong = types.ModuleType("toy_plugin.wrong")
    wrong.MEASUREMENT = MEASUREMENT
    monkeypatch.setitem(sys.modules, "toy_plugin.wrong", wrong)
    extra = Analysis("wrong", measurements=("toy_plugin.wrong",))  # a misnamed measurement
    monkeypatch.setattr(registry, "ANALYSES", (*registry.ANALYSES, extra))
    with pytest.raises(TypeError, match=r"toy_plugin.wrong must define MEASUREMENT, a Measurement named 'wrong'"):
        get_measurement("wrong")


def test_registered_toy_runs_in_a_sweep_and_is_plotted(toy, client, tmp_path):
    cfg = make_config("loading", {"noise": "0,1e-9", "omega": "3e-4,4e-4"}, seed=11, options={"scale": 2.0})
    res = run_sweep(cfg, tmp_path / "loading.nc", client=client)
    ds = res.dataset
    assert res.n_tasks == 2 * 1 + 2 * 3  # noise-free points: one chunk; noisy points: the default 3

    # the values, against the model's angles and the chunks' documented seeds
    model = DrumModel()
    omegas = np.array([3e-4, 4e-4])
    expected = 2.0 * (model.theta_m - model.theta_r) / omegas
    np.testing.assert_allclose(ds["t_load"].transpose("noise", "omega").values, [expected, expected], rtol=1e-15)
    assert ds["t_load"].attrs["units"] == "sqrt(d/g)"
    assert ds["fast"].dtype == np.int8 and ds["fast"].transpose("noise", "omega").values.tolist() == [[0, 1]] * 2
    assert ds["n_chunks"].transpose("noise", "omega").values.tolist() == [[1.0, 1.0], [3.0, 3.0]]
    coords = cfg.grid.coords((1, 1))  # noise 1e-9, omega 4e-4
    u = [np.random.default_rng(chunk_seed(cfg.seed, coords, k)).random() for k in range(3)]
    assert ds["u_mean"].values[1, 1] == math.fsum(u) / 3

    # points not computed hold the variables' fill values, in their types
    empty = assemble(cfg, {})
    assert empty["fast"].dtype == np.int8 and (empty["fast"].values == -1).all()
    assert np.isnan(empty["t_load"].values).all()

    # the figure its ``plot`` names, from the results as written to disk
    on_disk, _ = load_sweep(tmp_path / "loading.nc")
    fig = plot_sweep(on_disk)
    (ax,) = fig.get_axes()
    assert ax.get_title() == "toy: loading time"
    np.testing.assert_allclose([line.get_ydata() for line in ax.get_lines()], [expected, expected], rtol=1e-15)
