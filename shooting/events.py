"""Guards (event functions), their location on a step, and derivatives through events.

A :class:`Guard` feels like a ``solve_ivp`` event: a kernel ``g(t, x, u, p, data)`` plus
``direction`` (-1: fires when g goes from positive to non-positive, +1 the reverse, 0 both)
and ``terminal``. The event is located in two stages:

1. Illinois (regula falsi) on the step's dense output, cheap and accurate to the
   interpolant's order;
2. Illinois again on the *real* step from the step's start, g(x_rk(tau)), bracketed tightly
   around the first estimate, down to a few ulps in time (far below 1e-12).

Locating the root of the real, truncated step (not of the interpolant) makes the event state
the result of an ordinary Runge-Kutta step of length tau; its derivative is then that of the
discrete scheme: the sensitivity twin gives dx/dz and dx/dtau, and the implicit function
theorem on g = 0 gives dtau/dz. The jitted parts (location, ``event_correction``) live in
:mod:`shooting._locate`. A jump map after the event is a chain rule (:func:`jump_chain`).
In the limit of exact integration this product is the saltation matrix, which
:func:`saltation_matrix` computes from f-, f+ in closed form.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Guard:
    """An event function with solve_ivp-style ``direction`` and ``terminal``.

    ``kernel`` follows the contract ``g(t, x, u, p, data, out, jac, want_jac)``; ``out[0]`` is g.
    """

    kernel: Any
    direction: int = 0
    terminal: bool = True
    name: str = ""

    def __post_init__(self) -> None:
        if self.direction not in (-1, 0, 1):
            raise ValueError(f"direction must be -1, 0 or +1, not {self.direction!r}")


@dataclass(frozen=True)
class Jump:
    """A jump map ``x+ = Delta(t, x-, u, p, data)`` applied where a guard fires."""

    kernel: Any
    nx_plus: int | None = None
    name: str = ""


def jump_chain(jump: Any, t: float, x: np.ndarray, u: np.ndarray, p: np.ndarray,
               data: np.ndarray, dx: np.ndarray, du: np.ndarray, dp: np.ndarray,
               dt: np.ndarray, nx_plus: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """x+ = Delta(t, x, u, p) and its total derivative given dx, du, dp, dt w.r.t. any z.

    ``dx`` (nx, nz), ``du`` (nu, nz), ``dp`` (np, nz), ``dt`` (nz,) are the derivatives of the
    jump's arguments with respect to the caller's variables z.
    """
    nx, nu, npar = x.shape[0], u.shape[0], p.shape[0]
    m = nx if nx_plus is None else nx_plus
    out = np.empty(m)
    jac = np.zeros((m, nx + nu + npar + 1))
    jump(float(t), x, u, p, data, out, jac, True)
    d = jac[:, :nx] @ dx + jac[:, nx:nx + nu] @ du + jac[:, nx + nu:nx + nu + npar] @ dp
    d += np.outer(jac[:, -1], dt)
    return out, d


def saltation_matrix(f_minus: np.ndarray, f_plus: np.ndarray, g_x: np.ndarray,
                     jump_x: np.ndarray | None = None, g_t: float = 0.0,
                     jump_t: np.ndarray | None = None) -> np.ndarray:
    """Saltation matrix of an event, mapping fixed-time sensitivities just before to just after.

    ``Sigma = D + (f+ - D f- - D_t) g_x / (g_x f- + g_t)`` with D = dDelta/dx (identity when
    there is no jump). Sensitivities to u, p follow the same pattern with g_x, D replaced by
    their u, p columns added (see ``shooting._locate.event_correction``, which the core uses
    and which agrees with this to integration accuracy).
    """
    f_minus = np.asarray(f_minus, dtype=float)
    n = f_minus.shape[0]
    D = np.eye(n) if jump_x is None else np.asarray(jump_x, dtype=float)
    Dt = np.zeros(D.shape[0]) if jump_t is None else np.asarray(jump_t, dtype=float)
    denom = float(np.dot(g_x, f_minus) + g_t)
    if denom == 0.0:
        raise ZeroDivisionError("grazing event: dg/dt along the flow is zero")
    return D + np.outer(np.asarray(f_plus) - D @ f_minus - Dt, g_x) / denom
