"""The Dormand-Prince 5(4) pair and its step-size controller: the one definition of both.

The tableau, the embedded error weights ``E = b - b_hat`` and the quartic dense output
``P`` are those of ``scipy.integrate.RK45`` (Dormand & Prince 1980; dense output of
Shampine 1986). The compiled kernels use the arrays; the fast path's unrolled step uses
the scalars below, which are read from the same arrays.
"""

from __future__ import annotations

import numpy as np

__all__ = ["C", "A", "B", "E", "P", "SAFETY", "MIN_FACTOR", "MAX_FACTOR", "ERROR_EXPONENT"]

C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
A = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [1 / 5, 0.0, 0.0, 0.0, 0.0],
        [3 / 40, 9 / 40, 0.0, 0.0, 0.0],
        [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0],
        [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0],
        [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
    ]
)
B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
E = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
P = np.array(
    [
        [1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
        [0.0, 0.0, 0.0, 0.0],
        [0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
        [0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
        [0.0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
        [0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
        [0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
    ]
)

#: Step-size controller: ``h_new = h * clip(SAFETY * err^ERROR_EXPONENT, MIN_FACTOR, MAX_FACTOR)``,
#: ``err`` the RMS of the error estimate in units of ``atol + rtol |y|`` (Hairer, Norsett & Wanner I, II.4).
SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
#: ``-1 / (q + 1)`` with ``q = 4`` the order of the embedded error estimate.
ERROR_EXPONENT = -0.2

# the scalars of the unrolled step (drumflow._fastkernel), from the arrays above
A21 = float(A[1, 0])
A31, A32 = float(A[2, 0]), float(A[2, 1])
A41, A42, A43 = (float(x) for x in A[3, :3])
A51, A52, A53, A54 = (float(x) for x in A[4, :4])
A61, A62, A63, A64, A65 = (float(x) for x in A[5, :5])
B1, B3, B4, B5, B6 = float(B[0]), float(B[2]), float(B[3]), float(B[4]), float(B[5])
E1, E3, E4, E5, E6, E7 = float(E[0]), float(E[2]), float(E[3]), float(E[4]), float(E[5]), float(E[6])
