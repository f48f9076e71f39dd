"""contour_env.engine.fastmath against the C library (math.*), in units in the last place."""

import math

import numpy as np
import pytest
from numba import njit

from contour_env.engine import fastmath as fm


@njit(cache=True)
def _eval(which, xs, p):
    out = np.empty(xs.size)
    for i in range(xs.size):
        x = xs[i]
        if which == 0:
            out[i] = fm.sincos(x)[0]
        elif which == 1:
            out[i] = fm.sincos(x)[1]
        elif which == 2:
            out[i] = fm.expm1(x)
        elif which == 3:
            out[i] = fm.tanh(x)
        elif which == 4:
            out[i] = fm.log(x)
        elif which == 5:
            out[i] = fm.exp(x)
        else:
            out[i] = fm.powpos(x, p)
    return out


REF = {
    0: np.vectorize(math.sin),
    1: np.vectorize(math.cos),
    2: np.vectorize(math.expm1),
    3: np.vectorize(math.tanh),
    4: np.vectorize(lambda x: math.log(x) if x > 0 else (-math.inf if x == 0 else math.nan)),
    5: np.vectorize(math.exp),
}


def _ulps(got, want):
    same = (got == want) | (np.isnan(got) & np.isnan(want))
    spacing = np.spacing(np.abs(np.where(np.isfinite(want), want, 1.0)))
    d = np.abs(got - want) / np.maximum(spacing, 5e-324)
    return float(np.max(np.where(same, 0.0, d)))


RNG = np.random.default_rng(0)
TINY = RNG.standard_normal(20_000) * 10.0 ** RNG.uniform(-300, 0, 20_000)


@pytest.mark.parametrize(
    ("which", "xs", "max_ulp"),
    [
        (0, np.concatenate([RNG.uniform(-5, 5, 50_000), RNG.uniform(-3e3, 3e3, 50_000), TINY]), 1),
        (1, np.concatenate([RNG.uniform(-5, 5, 50_000), RNG.uniform(-3e3, 3e3, 50_000), TINY]), 1),
        (
            2,
            np.concatenate([RNG.uniform(-40, 40, 50_000), RNG.uniform(-700, 700, 10_000), TINY]),
            3,
        ),
        (3, np.concatenate([RNG.uniform(-30, 30, 50_000), TINY]), 3),
        (4, 10.0 ** RNG.uniform(-300, 300, 50_000), 1),
        (5, RNG.uniform(-700, 700, 50_000), 3),
    ],
)
def test_within_a_few_ulp_of_the_c_library(which, xs, max_ulp):
    assert _ulps(_eval(which, xs, 0.0), REF[which](xs)) <= max_ulp


@pytest.mark.parametrize("p", [0.5, 0.7188807406986868, 1.4, 0.4, -0.6, -0.5, 2.0, 1e-3])
def test_powpos_within_two_ulp(p):
    a = np.concatenate([10.0 ** RNG.uniform(-12, 2, 50_000), [1.0]])
    assert _ulps(_eval(6, a, p), a**p) <= 2


def test_special_values():
    inf, nan = math.inf, math.nan
    s = _eval(0, np.array([0.0, inf, nan]), 0.0)
    assert s[0] == 0.0 and np.isnan(s[1]) and np.isnan(s[2])
    assert np.all(np.isnan(_eval(1, np.array([inf, -inf, nan]), 0.0)))
    np.testing.assert_array_equal(_eval(3, np.array([50.0, -50.0, 0.0]), 0.0), [1.0, -1.0, 0.0])
    assert np.isnan(_eval(3, np.array([nan]), 0.0)[0])
    assert _eval(2, np.array([-1e4]), 0.0)[0] == -1.0
    np.testing.assert_array_equal(_eval(4, np.array([0.0, inf]), 0.0), [-inf, inf])
    np.testing.assert_array_equal(_eval(5, np.array([-800.0, 800.0]), 0.0), [0.0, inf])
    np.testing.assert_array_equal(_eval(6, np.array([0.0, inf]), 0.5), [0.0, inf])
    assert _eval(6, np.array([2.0]), 0.5)[0] == pytest.approx(2.0**0.5, rel=3e-16)
    np.testing.assert_array_equal(_eval(6, np.array([0.0, inf]), -0.5), [inf, 0.0])
    assert _eval(6, np.array([0.0]), 0.0)[0] == 1.0
    assert np.isnan(_eval(6, np.array([nan]), 0.7)[0])
