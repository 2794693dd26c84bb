"""Explicit Runge-Kutta schemes as data (Butcher tableaus), after ``scipy/integrate/_ivp/rk.py``.

Every scheme is fed to the one generic stepper in :mod:`shooting._rk` and to its sensitivity
twin; nothing in this module is code that steps. Conventions (scipy's):

* ``A`` (s, s), ``B`` (s,), ``C`` (s,) the tableau; ``C[0] == 0`` is required, because the
  stepper reuses the right-hand side at the end of a step as the first stage of the next.
* ``E`` (s + 1,) error weights on the stages plus the extra stage ``f(t_new, x_new)``; the
  local error estimate is ``ds * E @ K``. All zeros for a scheme without an embedded pair
  (then only fixed-step use is possible).
* ``P`` (s + 1, m) dense-output coefficients: ``x(s + theta ds) = x + ds * sum_k (K.T @ P)[:, k]
  * theta**(k + 1)``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Tableau(NamedTuple):
    """One explicit Runge-Kutta scheme; ``error_order`` is the order of the embedded estimate."""

    name: str
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    E: np.ndarray
    P: np.ndarray
    order: int
    error_order: int

    @property
    def n_stages(self) -> int:
        return self.B.shape[0]

    @property
    def adaptive(self) -> bool:
        """True when the scheme carries an embedded error estimate."""
        return bool(np.any(self.E != 0.0))


def hermite_dense(B: np.ndarray) -> np.ndarray:
    """Dense-output matrix ``P`` of the cubic Hermite interpolant through x_n, x_n+1, f_n, f_n+1.

    Used for schemes without a continuous extension of their own (RKF45); third order, which
    is enough for event location because events are refined on the real step afterwards.
    """
    s = B.shape[0]
    P = np.zeros((s + 1, 3))
    P[0, 0] = 1.0
    P[:s, 1] = 3.0 * B
    P[:s, 2] = -2.0 * B
    P[0, 1] -= 2.0
    P[s, 1] -= 1.0
    P[0, 2] += 1.0
    P[s, 2] += 1.0
    return P


def _tableau(name: str, A: list, B: list, C: list, E: list | None, P: np.ndarray | None,
             order: int, error_order: int) -> Tableau:
    A_ = np.ascontiguousarray(A, dtype=float)
    B_ = np.ascontiguousarray(B, dtype=float)
    C_ = np.ascontiguousarray(C, dtype=float)
    E_ = np.zeros(B_.shape[0] + 1) if E is None else np.ascontiguousarray(E, dtype=float)
    P_ = hermite_dense(B_) if P is None else np.ascontiguousarray(P, dtype=float)
    return Tableau(name, A_, B_, C_, E_, P_, order, error_order)


# Classical RK4 with its own third-order continuous extension
# b1(th) = th - 3th^2/2 + 2th^3/3, b2 = b3 = th^2 - 2th^3/3, b4 = -th^2/2 + 2th^3/3.
RK4 = _tableau(
    "RK4",
    A=[[0, 0, 0, 0], [1 / 2, 0, 0, 0], [0, 1 / 2, 0, 0], [0, 0, 1, 0]],
    B=[1 / 6, 1 / 3, 1 / 3, 1 / 6],
    C=[0, 1 / 2, 1 / 2, 1],
    E=None,
    P=np.array([[1, -3 / 2, 2 / 3], [0, 1, -2 / 3], [0, 1, -2 / 3], [0, -1 / 2, 2 / 3],
                [0, 0, 0]]),
    order=4,
    error_order=0,
)

# Runge-Kutta-Fehlberg 4(5), stepping with the fifth-order weights (local extrapolation);
# E = B5 - B4.
_RKF_B5 = [16 / 135, 0, 6656 / 12825, 28561 / 56430, -9 / 50, 2 / 55]
_RKF_B4 = [25 / 216, 0, 1408 / 2565, 2197 / 4104, -1 / 5, 0]
RKF45 = _tableau(
    "RKF45",
    A=[[0, 0, 0, 0, 0, 0],
       [1 / 4, 0, 0, 0, 0, 0],
       [3 / 32, 9 / 32, 0, 0, 0, 0],
       [1932 / 2197, -7200 / 2197, 7296 / 2197, 0, 0, 0],
       [439 / 216, -8, 3680 / 513, -845 / 4104, 0, 0],
       [-8 / 27, 2, -3544 / 2565, 1859 / 4104, -11 / 40, 0]],
    B=_RKF_B5,
    C=[0, 1 / 4, 3 / 8, 12 / 13, 1, 1 / 2],
    E=[b5 - b4 for b5, b4 in zip(_RKF_B5, _RKF_B4, strict=True)] + [0.0],
    P=None,
    order=5,
    error_order=4,
)

# Dormand-Prince 5(4), coefficients as in scipy's RK45 (Shampine's dense output).
DOPRI5 = _tableau(
    "DOPRI5",
    A=[[0, 0, 0, 0, 0, 0],
       [1 / 5, 0, 0, 0, 0, 0],
       [3 / 40, 9 / 40, 0, 0, 0, 0],
       [44 / 45, -56 / 15, 32 / 9, 0, 0, 0],
       [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0, 0],
       [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0]],
    B=[35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
    C=[0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1],
    E=[-71 / 57600, 0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40],
    P=np.array([
        [1, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
        [0, 0, 0, 0],
        [0, 131558114200 / 32700410799, -68118460800 / 10900136933,
         87487479700 / 32700410799],
        [0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
        [0, 127303824393 / 49829197408, -318862633887 / 49829197408,
         701980252875 / 199316789632],
        [0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
        [0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423]]),
    order=5,
    error_order=4,
)

# Dormand-Prince 8 (DOP853's eighth-order weights, Hairer, Norsett & Wanner, Solving ODEs I),
# used with fixed steps: 12 stages for an error ~h^8, where RK4 takes 4 for ~h^4 (a stiff
# spring ringing through a flight needs ~150 RK4 steps per interval). Coefficients as in
# scipy's dop853_coefficients; the lower triangle of A, row by row.
_DOP853_A_ROWS = [
    [],
    [
        0.05260015195876773
    ],
    [
        0.0197250569845379, 0.0591751709536137
    ],
    [
        0.02958758547680685, 0.0, 0.08876275643042054
    ],
    [
        0.2413651341592667, 0.0, -0.8845494793282861, 0.924834003261792
    ],
    [
        0.037037037037037035, 0.0, 0.0, 0.17082860872947386, 0.12546768756682242
    ],
    [
        0.037109375, 0.0, 0.0, 0.17025221101954405, 0.06021653898045596, -0.017578125
    ],
    [
        0.03709200011850479, 0.0, 0.0, 0.17038392571223998, 0.10726203044637328,
        -0.015319437748624402, 0.008273789163814023
    ],
    [
        0.6241109587160757, 0.0, 0.0, -3.3608926294469414, -0.868219346841726,
        27.59209969944671, 20.154067550477894, -43.48988418106996
    ],
    [
        0.47766253643826434, 0.0, 0.0, -2.4881146199716677, -0.590290826836843,
        21.230051448181193, 15.279233632882423, -33.28821096898486, -0.020331201708508627
    ],
    [
        -0.9371424300859873, 0.0, 0.0, 5.186372428844064, 1.0914373489967295,
        -8.149787010746927, -18.52006565999696, 22.739487099350505, 2.4936055526796523,
        -3.0467644718982196
    ],
    [
        2.273310147516538, 0.0, 0.0, -10.53449546673725, -2.0008720582248625,
        -17.9589318631188, 27.94888452941996, -2.8589982771350235, -8.87285693353063,
        12.360567175794303, 0.6433927460157636
    ],
]
_DOP853_B = [
    0.054293734116568765, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003,
    -5.801203960010585, 0.3111643669578199, -0.1521609496625161, 0.20136540080403034,
    0.04471061572777259
]
_DOP853_C = [
    0.0, 0.05260015195876773, 0.0789002279381516, 0.1183503419072274, 0.2816496580927726,
    0.3333333333333333, 0.25, 0.3076923076923077, 0.6512820512820513, 0.6,
    0.8571428571428571, 1.0
]
RK8 = _tableau(
    "RK8",
    A=[row + [0.0] * (12 - len(row)) for row in _DOP853_A_ROWS],
    B=_DOP853_B,
    C=_DOP853_C,
    E=None,
    P=None,
    order=8,
    error_order=0,
)

TABLEAUS: dict[str, Tableau] = {t.name.lower(): t for t in (RK4, RKF45, DOPRI5, RK8)}


def get_tableau(method: str | Tableau) -> Tableau:
    """Look a scheme up by name (case-insensitive: ``"rk4"``, ``"rkf45"``, ``"dopri5"``,
    ``"rk8"``)."""
    if isinstance(method, Tableau):
        return method
    try:
        return TABLEAUS[method.lower()]
    except KeyError:
        raise ValueError(f"unknown method {method!r}; choose from {sorted(TABLEAUS)}") from None
