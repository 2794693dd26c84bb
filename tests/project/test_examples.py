"""The scripts of examples/ run as a user runs them, and reach their known optima:

* cart_bounce: two phases and an impact, the closed-form least effort and impact speed;
* simplest_walker: the periodic gait of Garcia et al. (1998) at gamma = 0.009, the
  published fixed point (post-heel-strike state) to 1e-8;
* max_altitude: a maximized terminal cost, J* = 1/6 - g/2 and u*(t) = 1 - t.
Each solution is also certified by re-simulation with events.
"""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def load(name):
    spec = importlib.util.spec_from_file_location(f"examples_{name}", EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_cart_bounce_reaches_the_closed_form_optimum():
    """examples/cart_bounce.py reaches its closed-form optimum, certified."""
    ex = load("cart_bounce")
    J, speed, certified = ex.main()
    w_star, J_star = ex.optimum(ex.RESTITUTION)
    assert certified
    assert J == pytest.approx(J_star, rel=1e-8)
    assert speed == pytest.approx(w_star, rel=1e-6)


def test_simplest_walker_finds_the_published_fixed_point():
    """examples/simplest_walker.py finds Garcia's fixed point and step time, certified."""
    ex = load("simplest_walker")
    x, step_time, certified = ex.main()
    assert certified
    np.testing.assert_allclose(x, ex.GARCIA, atol=1e-8)
    assert step_time == pytest.approx(3.882, abs=5e-4)     # the paper's step time


def test_max_altitude_maximizes_its_terminal_cost():
    """examples/max_altitude.py maximizes its terminal cost to the analytic optimum."""
    ex = load("max_altitude")
    J, u, certified = ex.main()
    assert certified
    assert J == pytest.approx(1 / 6 - ex.GRAVITY / 2, rel=1e-9)
    np.testing.assert_allclose(u, 1 - np.linspace(0, 1, u.size), atol=1e-7)
