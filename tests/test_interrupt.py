"""Ctrl-C stops every run within a second or two and keeps what was complete (drumflow.interrupt)."""

import importlib
import json
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import drumflow as df
from drumflow.interrupt import RunInterrupted, StopRequest

# the module (``drumflow.simulate`` the attribute is the function)
sim_module = importlib.import_module("drumflow.simulation")

#: the longest a run may take to stop after SIGINT (generous: the test machine is shared)
RESPONSE_S = 3.0


def _interrupt_after(seconds: float) -> threading.Thread:
    """SIGINT to this process ``seconds`` after a run has taken over Ctrl-C (a StopRequest is active);
    the handler runs in the main thread, as on a real Ctrl-C."""
    done = threading.Event()

    def fire():
        while not done.is_set():
            handler = signal.getsignal(signal.SIGINT)
            if isinstance(getattr(handler, "__self__", None), StopRequest):
                time.sleep(seconds)
                thread.sent = time.perf_counter()  # type: ignore[attr-defined]
                os.kill(os.getpid(), signal.SIGINT)
                return
            time.sleep(0.01)

    thread = threading.Thread(target=fire, daemon=True)
    thread.cancel = done.set  # type: ignore[attr-defined]
    thread.start()
    return thread


@pytest.fixture(scope="module", autouse=True)
def _warm():
    # compile (or load) every kernel first: the interrupt must land in the kernels, not in numba's start
    df.simulate(omega=3e-4, avalanches=1)
    df.simulate(omega=3e-4, noise=1e-8, avalanches=4, seed=0)
    df.simulate(omega=3e-4, noise=1e-8, avalanches=2, seed=0, method="heun", chains=2)


# each run would take minutes if it went on; the interrupt comes after about a second
RUNS = {
    "fast": dict(omega=3e-4, noise=1e-8, avalanches=5_000_000, seed=1),
    "heun-2-chains": dict(omega=3e-4, noise=1e-8, avalanches=1_000_000, seed=1, method="heun", chains=2),
    "heun-1-chain": dict(omega=3e-4, noise=1e-8, avalanches=1_000_000, seed=1, method="heun"),
    "dopri5": dict(omega=3e-4, avalanches=5_000_000),
}


@pytest.mark.parametrize("name", list(RUNS))
def test_ctrl_c_stops_the_run_and_keeps_the_completed_avalanches(name):
    kw = RUNS[name]
    timer = _interrupt_after(1.0)
    try:
        with pytest.raises(RunInterrupted) as info:
            df.simulate(**kw)
        t_end = time.perf_counter()
    finally:
        timer.cancel()
    took = t_end - timer.sent
    assert took < RESPONSE_S, f"{name}: stopped {took:.2f} s after the interrupt"
    run = info.value.result
    assert isinstance(info.value, KeyboardInterrupt)  # code that does not know it stops as on Ctrl-C
    assert run.metadata["interrupted"] is True
    assert 0 < run.n_avalanches < kw["avalanches"]
    tab = run.avalanches
    # every kept row is a complete avalanche: its phases are all there and positive
    for col in ("tau_B", "tau_C", "tau_D"):
        assert np.all(np.isfinite(tab[col])) and np.all(tab[col] > 0), col


def test_stop_request_restores_the_handler():
    before = signal.getsignal(signal.SIGINT)
    with StopRequest() as stop:
        assert signal.getsignal(signal.SIGINT) is not before
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)  # the handler runs in this (main) thread at the next bytecode
        assert stop.requested
    assert signal.getsignal(signal.SIGINT) is before


def test_second_ctrl_c_raises_at_once():
    with pytest.raises(KeyboardInterrupt), StopRequest():
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)


@pytest.mark.parametrize(
    "kw",
    [
        dict(omega=3e-4, avalanches=6),
        dict(omega=3e-4, noise=1e-8, avalanches=5, seed=2, method="heun"),
        dict(omega=3e-4, noise=1e-8, avalanches=6, seed=2, method="heun", chains=2),
        dict(omega=4e-4, noise=1e-9, t_end=3000.0, seed=3, sample_every=7.0),
        dict(protocol=df.protocol.ramp(3e-4, 4.8e-4, 1e-7), sample_every=11.0),
    ],
    ids=["dopri5", "heun", "heun-chains", "t_end-samples", "ramp"],
)
def test_short_kernel_calls_change_no_number(monkeypatch, kw):
    """The kernels return to Python every STEP_CHUNK steps (for Ctrl-C); cutting there changes nothing."""
    ref = df.simulate(**kw)
    monkeypatch.setattr(sim_module, "STEP_CHUNK", 37)
    cut = df.simulate(**kw)
    assert ref.n_steps == cut.n_steps > 37 * 10  # it did return many times
    for k, v in ref.columns.items():
        np.testing.assert_array_equal(v, cut.columns[k], err_msg=k)
    if ref.samples is not None:
        assert ref.samples.equals(cut.samples)
    assert (ref.t_final, ref.theta_final, ref.v_final) == (cut.t_final, cut.theta_final, cut.v_final)


class _Bar:
    def __init__(self):
        self.values = []

    def update_to(self, x):
        self.values.append(x)

    def close(self):
        pass


def test_the_bar_moves_with_chains_on_threads(monkeypatch):
    bar = _Bar()
    monkeypatch.setattr(sim_module, "_progress", lambda *a, **k: bar)
    t = time.perf_counter()
    run = df.simulate(omega=3e-4, noise=1e-8, avalanches=3000, seed=4, method="heun", chains=2, progress=True)
    took = time.perf_counter() - t
    assert run.n_avalanches == 3000
    moving = sorted(set(bar.values))
    # the bar saw the work in progress (it is moved every 0.1 s), not only 0 and the end
    assert len([x for x in moving if 0 < x < 3000]) >= min(3, int(took / 0.1) - 2), (moving, took)


# ---------------------------------------------------------------- the command line, in its own process


@pytest.mark.slow
def test_cli_interrupt_keeps_an_existing_output_and_writes_the_part_beside_it(tmp_path):
    out = tmp_path / "keep.parquet"
    assert df.cli.main(["simulate", "--omega", "3e-4", "-n", "5", "-q", "--out", str(out)]) == 0
    before = out.read_bytes()
    cmd = [sys.executable, "-m", "drumflow", "simulate", "--omega", "3e-4", "--noise", "1e-8", "-n", "3000000"]
    cmd += ["--method", "heun", "--seed", "1", "-q", "--out", str(out), "--overwrite"]
    p = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    time.sleep(8.0)  # start-up and a few seconds of work
    t = time.perf_counter()
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert time.perf_counter() - t < RESPONSE_S + 1.0
    assert p.returncode == 130
    assert len(err.strip().splitlines()) == 1, err
    assert out.read_bytes() == before  # the complete earlier table is intact
    part = tmp_path / "keep.interrupted.parquet"
    if "interrupted after" in err and "nothing written" not in err:
        tab, meta = df.io.read_table(part)
        assert meta["interrupted"] is True and 0 < len(tab) < 3_000_000
        assert str(part.name) in err
    assert sorted(q.name for q in tmp_path.iterdir()) in (
        ["keep.parquet"],
        ["keep.interrupted.parquet", "keep.parquet"],
    )


def test_reproduce_interrupted_leaves_the_folder_as_it_was(tmp_path, monkeypatch):
    from drumflow.analysis import steady

    rp = importlib.import_module("drumflow.report.reproduce")

    (tmp_path / "report.md").write_text("an earlier complete run\n")
    (tmp_path / "results.json").write_text(json.dumps({"derived": {}}))
    (tmp_path / "fig1.png").write_bytes(b"old figure")
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}

    def stop(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(steady, "analyse_steady", stop)
    with pytest.raises(KeyboardInterrupt):
        rp.reproduce(tmp_path, quick=True, progress=False, overwrite=True)
    after = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    assert after == before
    staged = (
        json.loads((tmp_path / rp.STAGING / "results.json").read_text())
        if (tmp_path / rp.STAGING / "results.json").exists()
        else {}
    )
    assert "steady" not in staged  # the stages done are kept aside, not mixed into the folder


def test_reproduce_refuses_a_complete_run_without_overwrite(tmp_path, capsys):
    (tmp_path / "report.md").write_text("x")
    (tmp_path / "results.json").write_text("{}")
    t = time.perf_counter()
    assert df.cli.main(["reproduce", "--quick", "-q", "--out", str(tmp_path)]) == 2
    assert time.perf_counter() - t < 5  # refused before computing anything
    err = capsys.readouterr().err
    assert "--overwrite" in err and len(err.strip().splitlines()) == 1
    assert (tmp_path / "report.md").read_text() == "x"


def test_reproduce_commit_moves_everything_and_leaves_no_staging(tmp_path):
    rp = importlib.import_module("drumflow.report.reproduce")
    staging = tmp_path / rp.STAGING
    staging.mkdir()
    names = ["fig1.png", "results.json", "report.md"]
    for n in names:
        (staging / n).write_text(n)
    (tmp_path / "report.md").write_text("old")
    files = rp._commit(staging, tmp_path, [staging / n for n in names])
    assert [p.name for p in files] == names
    assert {p.name: p.read_text() for p in tmp_path.iterdir()} == {n: n for n in names}


def test_a_ctrl_c_as_the_run_ends_is_not_swallowed(monkeypatch):
    """A Ctrl-C that lands after the run's last check (here: during its only kernel call) still stops the caller."""
    real = StopRequest.__enter__

    def enter_and_press(self):
        out = real(self)
        os.kill(os.getpid(), signal.SIGINT)  # handled at once, in this thread: the flag is set
        time.sleep(0.01)
        return out

    monkeypatch.setattr(StopRequest, "__enter__", enter_and_press)
    for kw in (dict(omega=3e-4, avalanches=1), dict(omega=3e-4, noise=1e-8, avalanches=2, seed=0)):
        with pytest.raises(RunInterrupted) as info:
            df.simulate(**kw)
        assert info.value.result.metadata["interrupted"] is True


def test_an_ignored_sigint_stays_ignored():
    """A process started with SIGINT ignored (a background job, nohup ... &) is not made to take it."""
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with StopRequest() as stop:
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)
            assert not stop.requested
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, old)
