"""The built-in initial guess: a periodic hop built from the model's own natural dynamics.

A multiple-shooting NLP may start from states that do not satisfy the dynamics, but it
converges only from a guess in the right basin. The guess here is a SLIP-like hop whose
timing the morphology guess agrees with (what an independent implementation learned is
needed, see issue 7):

* stance lasts about half a period of the leg spring, T_s = pi sqrt(m / k_l)
  (``stance_fraction`` of it); the leg compresses by the half-sine force that carries the
  weight over the whole stride, and sweeps from +gamma_td to -gamma_td, where
  gamma_td makes the hip travel v T_s over the rolling foot;
* each flight phase lasts ``flight_time / 2``, ballistic, from and to the touchdown
  height; the leg swings from -gamma_td back to +gamma_td as a free oscillation of the
  hip spring, A sin(omega (t - T_f / 2)), that leaves and lands with the stance's sweep
  rate, so k_alpha = j omega^2 with j the leg's inertia about the hip (plus a PEA hip
  motor's reflected inertia);
* the motor no-load speeds give the swing and the leg's compression speed a margin
  (``speed_margin``) below their speed limits ubar (1 - c_lim);
* SEA motors hold still at zero (their controls balance the spring), PEA motors are
  idle.

The hop is periodic by construction (x(T) = v T), touches down and lifts off at the foot
height r_foot, and rolls its foot exactly in stance. :class:`HopGuess` holds the knobs;
a multi-start varies them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from monoped import kernels as kn
from monoped.knobs import HopGuess
from monoped.model import Monoped
from monoped.parameters import FREE_PARAMETER_INDEX
from shooting.guess import Guess


@dataclass(frozen=True)
class Hop:
    """The guessed hop's timing and geometry."""

    T_descent: float
    T_stance: float
    T_ascent: float
    gamma_td: float
    compression: float
    apex_height: float
    omega: float
    swing_amplitude: float
    parameters: np.ndarray


def _touchdown_angle(v: float, T_s: float, l: float, r: float) -> float:
    """gamma with 2 (l sin gamma + r gamma) = v T_s (hip travel over a rolling foot)."""
    target = 0.5 * v * T_s
    g = min(target / (l + r), 1.2)
    for _ in range(50):
        f = l * math.sin(g) + r * g - target
        g -= f / (l * math.cos(g) + r)
    return min(max(g, 0.0), 1.2)


def _swing_phase(ratio: float) -> float:
    """theta in (pi/2, pi) with tan(theta) / theta = -ratio: the half-phase of a swing
    gamma = A sin(omega (t - T_f / 2)) that leaves at -gamma_td and lands at +gamma_td
    with the stance's sweep rate -2 gamma_td / T_s, ratio = T_s / T_f, theta = omega T_f / 2."""
    lo, hi = 0.5 * math.pi + 1e-9, math.pi - 1e-9
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if math.tan(mid) / mid < -ratio:   # tan / theta rises from -inf to 0 here
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def design_hop(model: Monoped, velocity: float, knobs: HopGuess | None = None) -> Hop:
    """Timing, geometry and morphology of the guessed hop at ``velocity``."""
    k = knobs or HopGuess()
    f = model.fixed
    mt = f.m1 + f.m2 + f.m3
    T_s = k.stance_fraction * math.pi * math.sqrt(mt / k.k_l)
    T_f = k.flight_time
    l_td = k.leg_length
    gam = _touchdown_angle(velocity, T_s, l_td, f.r_foot)
    # half-sine vertical force carrying the weight over the stride
    peak = 0.5 * math.pi * mt * (T_s + T_f) / T_s
    compression = min(0.3 * l_td, peak / k.k_l)
    y_td = f.r_foot + l_td * math.cos(gam)
    apex = y_td + 0.5 * (0.5 * T_f) ** 2
    theta = _swing_phase(T_s / T_f)
    omega = 2.0 * theta / T_f
    amplitude = gam / math.sin(theta)
    p = model.parameter_vector()
    p[FREE_PARAMETER_INDEX["k_l"]] = k.k_l
    # swing and compression speeds the motors must allow
    w_hip = amplitude * omega
    w_leg = compression * math.pi / T_s
    c_a, c_l = f.c_lim_alpha, f.c_lim_l
    ub_a = k.ubar_alpha if k.ubar_alpha is not None else max(0.5, k.speed_margin * w_hip /
                                                            (1.0 - c_a))
    ub_l = k.ubar_l if k.ubar_l is not None else max(0.5, k.speed_margin * w_leg / (1.0 - c_l))
    p[FREE_PARAMETER_INDEX["ubar_alpha"]] = ub_a
    p[FREE_PARAMETER_INDEX["ubar_l"]] = ub_l
    if k.k_alpha is not None:
        k_a = k.k_alpha
    else:
        j = f.j2 + f.m2 * f.l2**2 + f.j3 + f.m3 * (l_td - f.l3) ** 2
        if model.hip == "PEA":
            j += f.j_unsc_alpha / ub_a**2
        k_a = j * omega**2
    p[FREE_PARAMETER_INDEX["k_alpha"]] = min(max(k_a, 1e-3), 1000.0)
    p[FREE_PARAMETER_INDEX["u_off_alpha"]] = 0.0
    p[FREE_PARAMETER_INDEX["u_off_l"]] = 0.0
    return Hop(0.5 * T_f, T_s, 0.5 * T_f, gam, compression, apex, omega, amplitude, p)


def hop_guess(model: Monoped, velocity: float, intervals: tuple[int, int, int],
              knobs: HopGuess | None = None) -> Guess:
    """The guess on the stride's grids (descent, stance, ascent; module docstring)."""
    k = knobs or HopGuess()
    hop = design_hop(model, velocity, k)
    guess = _hop_states(model, velocity, intervals, k, hop)
    ubar = motor_speeds_for(model, guess, k.speed_margin)
    if k.ubar_alpha is None or k.ubar_l is None:
        chosen = k.but(ubar_alpha=k.ubar_alpha if k.ubar_alpha is not None else ubar[0],
                       ubar_l=k.ubar_l if k.ubar_l is not None else ubar[1])
        # a parallel hip's spring is tuned with the reflected inertia of that motor
        guess = _hop_states(model, velocity, intervals, chosen,
                            design_hop(model, velocity, chosen))
    return guess


def motor_speeds_for(model: Monoped, guess: Guess, margin: float) -> tuple[float, float]:
    """No-load speeds ubar that let each motor do what the guessed motion asks of it.

    The speed limit ubar (1 - c_lim) must exceed the motor's peak speed w and the force
    limit c_lim P_max / ubar its peak force F, i.e. w / (1 - c) <= ubar <= c P / F. Both
    with the factor ``margin``: the fastest (lightest reflected inertia) such motor,
    c P / (margin F); if the two bounds conflict, their geometric mean; a motor with no
    force to make gets margin w / (1 - c) (at least 0.5).
    """
    f = model.fixed
    out = []
    for j, (c, pmax) in enumerate(((f.c_lim_alpha, f.P_max_alpha), (f.c_lim_l, f.P_max_l))):
        w = max(float(np.abs(_motor_speeds(model, s)[:, j]).max()) for s in guess.states)
        F = max(float(np.abs(u[:, j]).max()) for u in guess.controls)
        lo = w / (1.0 - c)
        if F <= 1e-9:
            ub = max(margin * lo, 0.5)
        else:
            hi = c * pmax / F
            ub = hi / margin if hi / margin >= margin * lo else math.sqrt(lo * hi)
        out.append(min(max(ub, 1e-3), 10.0))
    return out[0], out[1]


def _motor_speeds(model: Monoped, states: np.ndarray) -> np.ndarray:
    """Motor speeds w (n, 2): SEA motor velocity, PEA joint velocity (MODEL.md sec. 2)."""
    nq = model.nq
    out = np.zeros((states.shape[0], 2))
    for j, (motor, joint) in enumerate((("u_alpha", "alpha"), ("u_l", "l"))):
        name = motor if motor in model.coordinates else joint
        out[:, j] = states[:, nq + model.coordinates.index(name)]
    return out


def _hop_states(model: Monoped, velocity: float, intervals: tuple[int, int, int],
                knobs: HopGuess, hop: Hop) -> Guess:
    f = model.fixed
    nq = model.nq
    r = f.r_foot
    v = velocity
    gam, T_s = hop.gamma_td, hop.T_stance
    T_f = hop.T_descent + hop.T_ascent
    l_td = knobs.leg_length
    delta = hop.compression

    def state(q: dict[str, float], qd: dict[str, float]) -> np.ndarray:
        x = np.zeros(model.nx)
        for name, val in q.items():
            x[model.coordinates.index(name)] = val
        for name, val in qd.items():
            x[nq + model.coordinates.index(name)] = val
        return x

    def swing(t_since_liftoff: float) -> tuple[float, float]:
        ph = hop.omega * (t_since_liftoff - 0.5 * T_f)
        return hop.swing_amplitude * math.sin(ph), \
            hop.swing_amplitude * hop.omega * math.cos(ph)

    def descent(t: float) -> np.ndarray:
        g, gd = swing(hop.T_ascent + t)
        return state({"x": v * t, "y": hop.apex_height - 0.5 * t * t, "alpha": g, "l": l_td},
                     {"x": v, "y": -t, "alpha": gd})

    x_td = v * hop.T_descent
    contact = x_td + l_td * math.sin(gam) + r * gam

    def stance(t: float) -> np.ndarray:
        s = math.pi / T_s
        g = gam * (1.0 - 2.0 * t / T_s)
        gd = -2.0 * gam / T_s
        ll = l_td - delta * math.sin(s * t)
        lld = -delta * s * math.cos(s * t)
        sg, cg = math.sin(g), math.cos(g)
        return state({"x": contact - r * g - ll * sg, "y": r + ll * cg, "alpha": g, "l": ll},
                     {"x": -r * gd - lld * sg - ll * cg * gd, "y": lld * cg - ll * sg * gd,
                      "alpha": gd, "l": lld})

    x_lo = contact + r * gam + l_td * math.sin(gam)
    y_lo = r + l_td * math.cos(gam)
    vy = hop.T_ascent

    def ascent(t: float) -> np.ndarray:
        g, gd = swing(t)
        return state({"x": x_lo + v * t, "y": y_lo + vy * t - 0.5 * t * t, "alpha": g,
                      "l": l_td}, {"x": v, "y": vy - t, "alpha": gd})

    durations = np.array([hop.T_descent, hop.T_stance, hop.T_ascent])
    states = []
    for fn, N, T in zip((descent, stance, ascent), intervals, durations, strict=True):
        states.append(np.array([fn(t) for t in np.linspace(0.0, T, N + 1)]))
    # exact periodicity of the guess: the ascent ends where the descent starts, shifted
    states[2][-1] = states[0][0]
    states[2][-1][kn.Q_X] = v * durations.sum()
    controls = [holding_forces(model, s, hop.parameters) for s in states]
    return Guess(states, controls, hop.parameters, durations)


def holding_forces(model: Monoped, states: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Controls that hold every SEA motor still against its spring and damper (a series
    joint then moves like a parallel one with offset 0); zero on a PEA joint."""
    out = np.zeros((states.shape[0], model.nu))
    for i, x in enumerate(states):
        tau = model.generalized_forces(x[:model.nq], x[model.nq:], np.zeros(2), p)
        for j, coord in enumerate(("u_alpha", "u_l")):
            if coord in model.coordinates:
                out[i, j] = -tau[model.coordinates.index(coord)]
    return out


__all__ = ["Hop", "HopGuess", "design_hop", "holding_forces", "hop_guess"]
