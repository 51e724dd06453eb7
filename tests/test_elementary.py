"""The core's own sin, cos and tanh (crates/flexjoint-core/src/lane/, docs/theory.md T-eqs. 54-57)
against mpmath at 100 bits: at most 1 ulp from the exact value on about 10^6 arguments (uniform
over several ranges, near multiples of pi/2, the loop's own sine arguments, huge and special
values), and the same bits whether evaluated one at a time or 4 or 8 side by side.

``python tests/test_elementary.py`` prints the largest error per range (docs/performance.md).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from mpmath import libmp

from flexjoint import _core

PREC = 100  # bits of the reference: the error in ulps is resolved to about 2^-45
N = 150_000  # arguments per uniform range


def _uniform(rng: np.random.Generator, bound: float, n: int = N) -> np.ndarray:
    return rng.uniform(-bound, bound, n)


def sine_arguments() -> dict[str, np.ndarray]:
    """Arguments by range; 1,010,003 in all."""
    rng = np.random.default_rng(20261215)
    k = rng.integers(1, 1_000_000, 50_000).astype(np.float64)
    near = k * (np.pi / 2)  # the doubles nearest k pi/2: the reduction's hardest cancellations
    near = near + rng.integers(-3, 4, near.size) * np.spacing(near)
    # The loop: omega (t - t0) + phase at t = k Ts and the RK4 stage times, Ts = 1e-3, t <= 1e4 s.
    periods = rng.integers(0, 10_000_000, N).astype(np.float64)
    stage = rng.choice([0.0, 0.5e-3, 1e-3], N)
    huge = 10.0 ** rng.uniform(-3, 300, 100_000) * rng.choice([-1.0, 1.0], 100_000)
    return {
        "|x| < pi/4": _uniform(rng, np.pi / 4),
        "|x| < 2 pi": _uniform(rng, 2 * np.pi),
        "|x| < 1e3": _uniform(rng, 1e3),
        "|x| < 1e6": _uniform(rng, 1e6),
        "|x| = 10^U(-3, 300)": huge,
        "near k pi/2, k < 1e6": near,
        "5 t, t = k 1e-3 (+ h/2, h), t < 1e4 s": 5.0 * (periods * 1e-3 + stage),
        "q in [-10, 10]": _uniform(rng, 10.0, 100_000),
        "tiny and subnormal": np.concatenate([_uniform(rng, 1e-8, 5_000), _uniform(rng, 1e-300, 5_000), [5e-324, -5e-324, 2.2250738585072014e-308]]),
    }


def tanh_arguments() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(43)
    return {
        "|x| < 0.625 (rational)": _uniform(rng, 0.625, 100_000),
        "0.625 <= |x| < 3": rng.uniform(0.625, 3.0, 100_000) * rng.choice([-1.0, 1.0], 100_000),
        "3 <= |x| < 25": rng.uniform(3.0, 25.0, 50_000) * rng.choice([-1.0, 1.0], 50_000),
        "tiny and subnormal": np.concatenate([_uniform(rng, 1e-8, 5_000), [5e-324, -5e-324, 1e-300]]),
    }


def _split(value: tuple) -> tuple[float, float]:
    """The exact value as hi + lo (hi the nearest double, lo the rest rounded)."""
    hi = libmp.to_float(value)
    return hi, libmp.to_float(libmp.mpf_sub(value, libmp.from_float(hi), PREC))


def exact_sin_cos(x: np.ndarray) -> np.ndarray:
    """Columns sin hi, sin lo, cos hi, cos lo (mpmath, PREC bits; its reduction is exact)."""
    out = np.empty((x.size, 4))
    for i, v in enumerate(x.tolist()):
        c, s = libmp.mpf_cos_sin(libmp.from_float(v), PREC)
        out[i, 0:2] = _split(s)
        out[i, 2:4] = _split(c)
    return out


def exact_tanh(x: np.ndarray) -> np.ndarray:
    out = np.empty((x.size, 2))
    for i, v in enumerate(x.tolist()):
        out[i] = _split(libmp.mpf_tanh(libmp.from_float(v), PREC))
    return out


def ulps(ours: np.ndarray, hi: np.ndarray, lo: np.ndarray) -> np.ndarray:
    """|ours - exact| in ulps of the exact value (the ulp of its binade; 2^-1074 at least)."""
    mantissa, exponent = np.frexp(hi)
    # An exact value just below a power of two has the ulp of the binade below.
    below = (np.abs(mantissa) == 0.5) & (np.sign(lo) == -np.sign(hi))
    ulp = np.ldexp(1.0, np.maximum(exponent - 53 - below, -1074))
    with np.errstate(invalid="ignore"):
        return np.abs((ours - hi) - lo) / ulp  # ours - hi is exact: they are within a factor 2


def max_ulps(name: str, args: dict[str, np.ndarray]) -> dict[str, float]:
    worst = {}
    for label, x in args.items():
        if name == "tanh":
            ref = exact_tanh(x)
            pairs = [("tanh", ref[:, 0], ref[:, 1])]
        else:
            ref = exact_sin_cos(x)
            pairs = [("sin", ref[:, 0], ref[:, 1]), ("cos", ref[:, 2], ref[:, 3])]
        for fn, hi, lo in pairs:
            nonzero = hi != 0.0  # only sin(+-0) is exactly 0; its sign is checked below
            worst[f"{fn}, {label}"] = float(np.max(ulps(_core._elementary(fn, x, 1), hi, lo)[nonzero]))
    return worst


@pytest.fixture(scope="module")
def sine_errors() -> dict[str, float]:
    return max_ulps("sin", sine_arguments())


def test_sine_arguments_are_a_million_including_huge_ones():
    args = np.concatenate(list(sine_arguments().values()))
    assert args.size >= 1_000_000
    assert np.max(np.abs(args)) > 1e299 and np.sum(np.abs(args) > 1.7e6) > 10_000


def test_sin_and_cos_are_within_one_ulp_of_the_exact_value(sine_errors):
    too_far = {label: e for label, e in sine_errors.items() if e > 1.0}
    assert not too_far, too_far
    # And the measurement measures: the kernels are not correctly rounded everywhere.
    assert max(sine_errors.values()) > 0.5


def test_tanh_is_within_one_ulp_of_the_exact_value():
    errors = max_ulps("tanh", tanh_arguments())
    too_far = {label: e for label, e in errors.items() if e > 1.0}
    assert not too_far, too_far


def test_the_ulp_measure_itself():
    # 1 + 2^-52 against exact 1: one ulp.
    assert ulps(np.array([1.0 + 2.0**-52]), np.array([1.0]), np.array([0.0]))[0] == 1.0
    # Exact 1 - 2^-54 (hi = 1, lo = -2^-54) is in the binade below 1, whose ulp is 2^-53:
    # 1.0 is 0.5 ulp from it, 1 - 2^-52 is 1.5 ulp (0.75 if the ulp of 1 were taken).
    exact = (np.array([1.0, 1.0]), np.array([-(2.0**-54)] * 2))
    assert list(ulps(np.array([1.0, 1.0 - 2.0**-52]), *exact)) == [0.5, 1.5]
    assert ulps(np.array([5e-324]), np.array([0.0 + 1e-323]), np.array([0.0]))[0] == 1.0


@pytest.mark.parametrize("name", ["sin", "cos", "tanh"])
@pytest.mark.parametrize("width", [4, 8])
def test_every_width_gives_the_bits_of_one_at_a_time(name, width):
    args = np.concatenate(list(sine_arguments().values()) + [np.array([np.nan, -np.nan, np.inf, -np.inf, -0.0, 0.0, 1e308])])
    one = _core._elementary(name, args, 1)
    many = _core._elementary(name, args, width)
    assert np.array_equal(one.view(np.uint64), many.view(np.uint64))


@pytest.mark.parametrize("x", [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, -1e-300, math.inf, -math.inf, math.nan, 1e-9])
def test_special_values_are_those_of_the_c_library(x):
    for name, ref in [("sin", math.sin), ("cos", math.cos), ("tanh", math.tanh)]:
        try:
            want = ref(x)
        except ValueError:  # math.sin(inf): the C library's NaN
            want = math.nan
        got = float(_core._elementary(name, np.array([x]), 1)[0])
        if math.isnan(want):
            assert math.isnan(got), (name, x)
        else:
            assert got == want and math.copysign(1.0, got) == math.copysign(1.0, want), (name, x, got, want)


def test_unknown_function_or_width_is_an_error():
    with pytest.raises(ValueError, match="no function"):
        _core._elementary("exp", np.array([1.0]), 1)
    with pytest.raises(ValueError, match="no function"):
        _core._elementary("sin", np.array([1.0]), 3)


if __name__ == "__main__":
    for fn, args in [("sin", sine_arguments()), ("tanh", tanh_arguments())]:
        for label, e in max_ulps(fn, args).items():
            print(f"{label:55s} max {e:.4f} ulp")
