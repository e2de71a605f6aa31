"""Every implementation of the equations against an independent reference, at random points.

The reference is the model written out here from the paper (and from the exponential law's
definition) in numpy, and its Jacobian by central differences. Every place that evaluates
the equations -- the compiled module, its Python twin, the kernels' drift and event
functions, the fast path's shifted-angle variants, the model's methods, the analyses'
vector fields and the benchmark baseline -- must agree with it to round-off.
"""

import importlib
import math
import sys
from pathlib import Path

import numba
import numpy as np
import pytest

import drumflow as df
from drumflow import _equations as EQ
from drumflow import _fastkernel as FK
from drumflow import _kernels as K
from drumflow.analysis import slowdown, steady

# The equations as a compiled kernel evaluates them (they are registered with numba and
# compiled where a kernel calls them); the module's functions themselves run in Python.
compiled_drift = numba.njit(lambda v, s, c, w, p: EQ.slip_drift(v, s, c, w, p))
compiled_jacobian = numba.njit(lambda v, s, c, p: EQ.jacobian(v, s, c, p))
compiled_friction = numba.njit(lambda v, c, p: EQ.friction(v, c, p))

LAWS = ("paper", "exponential")


def reference(v, th, omega, m):
    """``(dv/dt, dtheta/dt)`` written from the definitions (not from the package)."""
    c = np.cos(th)
    x = m.alpha1 * v * v / c
    weak = 1.0 / (1.0 + x) if m.law == "paper" else np.exp(-x)
    F = m.beta * v * v + m.alpha * c * weak
    return np.sin(th) - F, -m.rho * v * np.tan(th) + omega


def reference_jacobian(v, th, omega, m, h=1e-6):
    """Central differences of :func:`reference` (error ``O(h^2)`` ~ 1e-12 relative)."""
    fvp, ftp = reference(v + h, th, omega, m)
    fvm, ftm = reference(v - h, th, omega, m)
    fv_tp, ft_tp = reference(v, th + h, omega, m)
    fv_tm, ft_tm = reference(v, th - h, omega, m)
    return ((fvp - fvm) / (2 * h), (fv_tp - fv_tm) / (2 * h), (ftp - ftm) / (2 * h), (ft_tp - ft_tm) / (2 * h))


def random_cases(rng, n=40):
    """Random parameters with ``c > 1`` and random states in and around the physical range."""
    for _ in range(n):
        alpha = rng.uniform(0.3, 2.0)
        alpha1 = rng.uniform(0.5, 5.0)
        beta = rng.uniform(0.05, 1.0) * alpha * alpha1  # c = alpha alpha1 / beta in (1, 20)
        law = LAWS[int(rng.integers(2))]
        m = df.DrumModel(alpha=alpha, alpha1=alpha1, beta=beta, rho=10 ** rng.uniform(-4, -2), law=law)
        yield m, rng.uniform(0.0, 2.5), rng.uniform(0.1, 1.4), rng.uniform(1e-5, 1e-3)


@pytest.fixture(scope="module")
def baseline_drift():
    """The benchmark baseline's drift, imported as the benchmark imports it."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    try:
        return importlib.import_module("baseline")._drift
    finally:
        sys.path.pop(0)


def test_every_drift_agrees_with_the_reference(rng, baseline_drift):
    pt = np.zeros(1)
    for m, v, th, w in random_cases(rng):
        p = m.kernel_params()
        ref = reference(v, th, w, m)
        s, c = math.sin(th), math.cos(th)
        d = rng.uniform(-0.01, 0.01)  # the fast path's shifted angle
        s0, c0 = math.sin(th - d), math.cos(th - d)
        got = {
            "compiled": compiled_drift(v, s, c, w, p),
            "python": EQ.slip_drift(v, s, c, w, p),
            "kernels.rhs": K.rhs(0.0, v, th, False, p, pt, np.full(1, w)),
            "kernels.drift_w": K.drift_w(v, th, False, w, p),
            "fast.slip_rhs": FK.slip_rhs(v, th, w, p)[:2],
            "fast._drift_near": FK._drift_near(v, d, s0, c0, w, p)[:2],
            "fast._slip_rhs_near": FK._slip_rhs_near(v, d, s0, c0, w, p)[:2],
            "model.drift": tuple(float(x) for x in m.drift(th, v, w)),
            "steady.vector_field": tuple(steady.vector_field(m, w)([v, th])),
            "slowdown._field": tuple(slowdown._field(m, w)[0](0.0, np.array([v, th]))),
            "baseline": baseline_drift(v, th, w, p),
        }
        for name, (a, b) in got.items():
            assert a == pytest.approx(ref[0], rel=1e-13, abs=1e-14), (name, m, v, th)
            assert b == pytest.approx(ref[1], rel=1e-13, abs=1e-16), (name, m, v, th)
        assert float(m.friction(th, v)) == pytest.approx(math.sin(th) - ref[0], rel=1e-13, abs=1e-14)
        assert compiled_friction(v, c, p) == pytest.approx(math.sin(th) - ref[0], rel=1e-13, abs=1e-14)
        assert K.event_fn(2, v, th, p) == pytest.approx(ref[0], rel=1e-13, abs=1e-14)


def test_every_jacobian_agrees_with_finite_differences(rng):
    for m, v, th, w in random_cases(rng):
        p = m.kernel_params()
        ref = reference_jacobian(v, th, w, m)
        s, c = math.sin(th), math.cos(th)
        got = {
            "compiled": compiled_jacobian(v, s, c, p),
            "python": EQ.jacobian(v, s, c, p),
            "fast.slip_rhs": FK.slip_rhs(v, th, w, p)[2:6],
            "slowdown._field": slowdown._field(m, w)[1](v, th),
        }
        for name, jac in got.items():
            for a, b in zip(jac, ref, strict=True):
                assert float(a) == pytest.approx(b, rel=1e-7, abs=1e-9), (name, m, v, th)


def test_fold_is_the_minimum_of_the_friction(rng):
    """``v_r(theta)`` from the closed form of each law is where ``dF/dv = 0``, and the fold gap is ``v - v_r``."""
    for m, v, th, _ in random_cases(rng):
        p = m.kernel_params()
        c = math.cos(th)
        vr = float(m.v_r_of(th))
        assert EQ.fold_velocity(c, p) == pytest.approx(vr, rel=1e-14)
        dFdv = -EQ.jacobian(vr, math.sin(th), c, p)[0]
        assert abs(dFdv) < 1e-12
        assert EQ.fold_gap(v, c, p) == pytest.approx(v - vr, rel=1e-13, abs=1e-15)
        assert K.event_fn(3, v, th, p) == pytest.approx(v - vr, rel=1e-13, abs=1e-15)


def test_the_equations_run_on_arrays_and_compiled_to_the_same_bits(rng):
    m = df.DrumModel(law="exponential")
    p = m.kernel_params()
    v = rng.uniform(0, 2, 50)
    th = rng.uniform(0.3, 1.2, 50)
    fv, ft = EQ.slip_drift(v, np.sin(th), np.cos(th), 3e-4, p)
    for i in range(v.size):
        a, b = compiled_drift(v[i], math.sin(th[i]), math.cos(th[i]), 3e-4, p)
        assert fv[i] == pytest.approx(a, rel=1e-15, abs=1e-16) and ft[i] == pytest.approx(b, rel=1e-15)
    # one text, two ways of running it: with + - * / only (the paper's law), Python and the
    # compiled code agree to the bit (the exponential law's exp may differ in the last bit)
    q = df.DrumModel().kernel_params()
    for i in range(v.size):
        args = (v[i], math.sin(th[i]), math.cos(th[i]), 3e-4, q)
        assert EQ.slip_drift(*args) == compiled_drift(*args)
    # the laws are drumflow.friction's own functions, not copies
    from drumflow import friction

    assert EQ.dry is friction.dry and EQ.dry_derivatives is friction.dry_derivatives
