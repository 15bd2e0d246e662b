"""The step's fast paths on the compiled sea.yaml controller: prepared exponents and one finiteness test.

``spow: fast`` (``fast16``) prepares each exponent when a set is accepted (float: ``expo_q``,
``expo_c``, ``expo_lim``; double: ``expo_hi``, ``expo_lo``, ``expo_lim`` in ``<name>_derived``,
lowered by ``codegen/lower_power.py``); ``_step`` tests
all of x for inf and NaN with one OR of ``(exp_mask & ~bits) - 1`` and classifies x_i only
when that says one is not finite.
"""

from __future__ import annotations

import itertools
import math
import struct
from typing import Callable

import numpy as np
import pytest

from conftest import EXAMPLES

OK, EINPUT, EPARAM = 0, 2, 1
GOOD = dict(K=[1.0, 4.0, 6.0, 4.0], ell=200.0, u_min=-1.0, u_max=1.0)
SPLIT_BITS = {"double": 26}  # expo_hi: on the 2^-bits grid (fastpow_double.c.inc)
S_OVERFLOW = 1 << 5  # SEA_S_OVERFLOW: bit n + 1
PACK = {"float": ("<f", "<I"), "double": ("<d", "<Q")}


def _significant_bits(v: float, scalar: str) -> int:
    """Bits from the leading one to the last one of v's significand in the scalar type."""
    fmt, ifmt = PACK[scalar]
    mant = struct.unpack(ifmt, struct.pack(fmt, v))[0] & ((1 << (23 if scalar == "float" else 52)) - 1)
    mant |= 1 << (23 if scalar == "float" else 52)
    return mant.bit_length() - (mant & -mant).bit_length() + 1


@pytest.fixture(params=[("double", "fast"), ("float", "fast"), ("float", "fast16")], ids=lambda v: "-".join(v))
def fast(request: pytest.FixtureRequest, build: Callable):
    scalar, spow = request.param
    return scalar, build(EXAMPLES[0], [f"controller.scalar={scalar}", f"controller.spow={spow}"])[1]


@pytest.mark.parametrize("tau", [-0.1, -0.2, -0.05, 0.0, -1e-9])
def test_prepared_exponents_are_an_exact_split(fast, tau: float) -> None:
    scalar, module = fast
    ctrl = module.new()
    assert ctrl.set_params(**GOOD, tau=tau) == OK
    ctrl.step([0.0] * 4)  # adopts the set
    act = ctrl.c.act
    for i in range(4):
        if scalar == "float":  # q = p 2^32, c = 126 2^24 - p 2^31 (mod 2^32), exact integers
            p, q, c, lim = act.expo[i], act.expo_q[i], act.expo_c[i], act.expo_lim[i]
            if p < 1.0:
                assert q == int(p * 2 ** 32) and q == p * 2 ** 32 and c == (126 * 2 ** 24 - q // 2) % 2 ** 32
                assert lim == 0xFE000000
            else:
                assert (q, c, lim) == (0, 1, 0)  # p == 1: the identity (rare) path
            continue
        p, hi, lo, lim = act.expo[i], act.expo_hi[i], act.expo_lo[i], act.expo_lim[i]
        bits = SPLIT_BITS[scalar]
        assert hi + lo == p and _significant_bits(hi, scalar) <= bits
        # hi on the 2^-bits grid (its integer part is what the power's integer arithmetic takes)
        assert (hi * 2.0 ** bits).is_integer() and abs(lo) < (2.0 ** -bits if p < 1.0 else p * 2.0 ** (1 - bits))
        assert (lim != 0) == (0.0 < p < 1.0)  # p == 1 takes the identity (rare) path


@pytest.mark.parametrize("scalar,spow", [("double", "fast"), ("float", "fast"), ("float", "fast16")])
def test_tau_zero_is_the_same_linear_law_with_either_power(scalar: str, spow: str, build: Callable) -> None:
    """p == 1: the fast power's prepared bound sends every term to its exact identity."""
    _, fast_mod = build(EXAMPLES[0], [f"controller.scalar={scalar}", f"controller.spow={spow}"])
    _, libm_mod = build(EXAMPLES[0], [f"controller.scalar={scalar}"])
    a, b = fast_mod.new(), libm_mod.new()
    assert a.set_params(**GOOD, tau=0.0) == OK and b.set_params(**GOOD, tau=0.0) == OK
    rng = np.random.default_rng(7)
    for _ in range(300):
        x = rng.normal(0.0, 1e-3, 4) * np.array([1.0, 10.0, 1.0, 10.0])
        assert a.step(x) == b.step(x)


def test_a_new_set_re_prepares_its_exponents(fast) -> None:
    """Through tau = 0 (every bound 0) and back: u as from an instance that saw only the last set."""
    _, module = fast
    through, direct = module.new(), module.new()
    x = [2e-3, -1e-2, 5e-4, 3e-2]
    for tau in (0.0, -0.15, 0.0):
        assert through.set_params(**GOOD, tau=tau) == OK
        through.step(x)
    assert through.set_params(**GOOD, tau=-0.15) == OK and direct.set_params(**GOOD, tau=-0.15) == OK
    through.set_tick(5)
    direct.set_tick(5)
    assert through.step(x) == direct.step(x)


def _step_bits(ctrl, words: list[int], scalar: str) -> tuple[int, float, int]:
    """_step on x given as bit patterns (payloads and signs that a float from Python would not keep)."""
    _, ifmt = PACK[scalar]
    raw = b"".join(struct.pack(ifmt, w) for w in words)
    ctrl.ffi.memmove(ctrl._x, raw, len(raw))
    rc = int(ctrl.call("step", ctrl.c, ctrl._x, ctrl._u))
    return rc, float(ctrl._u[0]), ctrl.status()


def _patterns(scalar: str) -> tuple[list[int], list[int]]:
    """(non-finite, finite) bit patterns: quiet and signalling NaNs with payloads, +-inf; the edges of finite."""
    if scalar == "float":
        exp, top, sign = 0x7F800000, 0x007FFFFF, 0x80000000
    else:
        exp, top, sign = 0x7FF0000000000000, 0x000FFFFFFFFFFFFF, 0x8000000000000000
    bad = [exp, exp | 1, exp | top, exp | (top + 1) // 2, exp | 0x5A5]
    bad += [w | sign for w in bad]
    fmt, ifmt = PACK[scalar]
    big = struct.unpack(ifmt, struct.pack(fmt, 1e-3))[0]
    good = [0, sign, 1, sign | 1, top, exp - 1, (exp - 1) | sign, big]  # zeros, subnormals, largest finite
    return bad, good


@pytest.mark.parametrize("scalar", ["double", "float"])
@pytest.mark.parametrize("spow", ["libm", "fast"])
def test_one_finiteness_test_flags_exactly_the_non_finite_entries(scalar: str, spow: str, build: Callable) -> None:
    _, module = build(EXAMPLES[0], [f"controller.scalar={scalar}", f"controller.spow={spow}"])
    ctrl = module.new()
    assert ctrl.set_params(**GOOD, tau=-0.1, u_safe=0.5) == OK
    bad, good = _patterns(scalar)
    rng = np.random.default_rng(3)
    for mask in range(16):
        for _ in range(6):
            pick = [bad if mask >> i & 1 else good for i in range(4)]  # by index: numpy would round 64-bit words
            words = [w[int(rng.integers(len(w)))] for w in pick]
            rc, u, status = _step_bits(ctrl, words, scalar)
            if mask:
                assert (rc, u, status) == (EINPUT, 0.5, mask), [hex(w) for w in words]
            else:  # finite: OK, or the overflow of huge entries (inf - inf gives EINPUT, flagged as overflow)
                assert status & 0xF == 0 and (rc == OK or status & S_OVERFLOW), [hex(w) for w in words]
                assert math.isfinite(u)


def test_every_single_non_finite_entry_in_every_position(fast) -> None:
    scalar, module = fast
    ctrl = module.new()
    bad, _ = _patterns(scalar)
    for i, w in itertools.product(range(4), bad):
        words = [0] * 4
        words[i] = w
        assert _step_bits(ctrl, words, scalar) == (EINPUT, 0.0, 1 << i)


@pytest.mark.parametrize("spow", ["fast", "fast16"])
def test_float_fast_power_refuses_exponents_below_its_range(spow: str, build: Callable) -> None:
    """1 + n tau < 2^-5 (the least exponent the float fast powers take): _set_params refuses the
    tau and keeps the previous set, as ftcgen.symbolic.acceptance decides; libm takes it."""
    from ftcgen.model import FAST_POWER_MIN_EXPONENT
    n = 4
    edge = (FAST_POWER_MIN_EXPONENT - 1.0) / n  # 1 + n tau = 2^-5 exactly in float
    from ftcgen.symbolic.acceptance import SetParamsRule
    model, fast_mod = build(EXAMPLES[0], ["controller.scalar=float", f"controller.spow={spow}"])
    libm_model, libm_mod = build(EXAMPLES[0], ["controller.scalar=float"])
    ctrl, libm = fast_mod.new(), libm_mod.new()
    below = float(np.nextafter(np.float32(edge), np.float32(-1.0)))
    for m, mod in ((model, fast_mod), (libm_model, libm_mod)):  # the Python rule decides as the C does
        rule = SetParamsRule(m)
        for tau in (edge, below, -0.24999, -0.1, 0.0):
            assert rule.accepts(GOOD["K"], tau, GOOD["ell"], GOOD["u_min"], GOOD["u_max"]) == \
                (mod.new().set_params(**GOOD, tau=tau) == OK), (m.codegen.spow, tau)
    assert ctrl.set_params(**GOOD, tau=edge) == OK
    assert ctrl.set_params(**GOOD, tau=below) == EPARAM and ctrl.set_params(**GOOD, tau=-0.24999) == EPARAM
    assert libm.set_params(**GOOD, tau=below) == OK
    ctrl.step([1e-3, 0.0, 0.0, 0.0])
    assert ctrl.c.act.expo[0] == np.float32(FAST_POWER_MIN_EXPONENT)  # the accepted edge set stays
