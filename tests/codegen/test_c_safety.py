"""The safety promises of docs/c-api.md, on the compiled sea.yaml controller in double and float.

Never silently dead (zero-filled, garbage and refused-defaults instances), u_safe,
and every _status bit: x_i and r non-finite, overflow from finite inputs (saturated
toward its sign, or EINPUT), saturation low and high, no parameter set.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from conftest import EXAMPLES
from ftcgen.codegen.render import render, render_cdef
from ftcgen.pipeline import HOST_BENCH, emit, generate_sources, load_model
from ftcgen.sim.cbuild import compile_unit

OK, EPARAM, EINPUT = 0, 1, 2
GOOD = dict(K=[1.0, 4.0, 6.0, 4.0], tau=-0.1, ell=200.0, u_min=-1.0, u_max=1.0)
LINEAR = dict(GOOD, tau=0.0, ell=1.0)  # u linear in x: scale_i = c_i (35000 for x3, x4)


@pytest.fixture(params=["double", "float"])
def sea(request: pytest.FixtureRequest, build: Callable):
    return build(EXAMPLES[0], [f"controller.scalar={request.param}"])


def bits(module) -> dict[str, int]:
    """The <NAME>_S_... macros of the header, by suffix (X0.., R, OVERFLOW, ...)."""
    prefix = f"{module.unit.NAME}_S_"
    return {m[len(prefix):]: int(v.rstrip("u"), 16) for m, v, _ in module.unit.status_macros}


def test_status_bit_positions(sea) -> None:
    """bit i: x_i; bit n: r; n+1 overflow; n+2 saturated low; n+3 saturated high."""
    model, module = sea
    b, n = bits(module), model.n
    assert [b[f"X{i}"] for i in range(n)] == [1 << i for i in range(n)]
    assert (b["R"], b["OVERFLOW"], b["SAT_LOW"], b["SAT_HIGH"]) == (1 << n, 1 << (n + 1), 1 << (n + 2), 1 << (n + 3))
    header = generate_sources(model)[2]["sea.h"]
    for name, value in b.items():
        assert f"#define SEA_S_{name} 0x{value:08x}u" in header


def _raw(module, fill: bytes | None = None):
    """A <name>_ctrl that _init never saw: zero-filled (cffi) or overwritten with ``fill``."""
    c = module.ffi.new(f"{module.unit.name}_ctrl *")
    if fill is not None:
        size = module.ffi.sizeof(c[0])
        module.ffi.memmove(c, (fill * (size // len(fill) + 1))[:size], size)
    return c


def _dead(module, c) -> None:
    """Both steps: EPARAM, u = 0, not one byte of the instance changed; _status says why."""
    ffi, lib, name = module.ffi, module.lib, module.unit.name
    n = module.unit.n
    x, r, u = ffi.new(f"{name}_real[{n}]", [0.1] * n), ffi.new(f"{name}_real[{n + 1}]"), ffi.new(f"{name}_real *")
    before = bytes(ffi.buffer(c))
    for call in (lambda: lib.sea_step(c, x, u), lambda: lib.sea_step_ref(c, x, r, u)):
        u[0] = 123.0
        assert call() == EPARAM and u[0] == 0.0
        assert bytes(ffi.buffer(c)) == before
    assert lib.sea_status(c) == bits(module)["NO_PARAMS"]


def _woken_like_init(module, c) -> None:
    """After an accepted _set_params, c steps from tick 0 exactly as an instance that ran _init first."""
    ffi, lib = module.ffi, module.lib
    ref = module.new()
    assert ref.init_rc == OK
    fresh = ref.params(**GOOD)
    assert lib.sea_set_params(c, fresh) == OK and lib.sea_set_params(ref.c, fresh) == OK
    x, u, ur = ffi.new("sea_real[4]"), ffi.new("sea_real *"), ffi.new("sea_real *")
    rng = np.random.default_rng(5)
    for k in range(20):
        for i, v in enumerate(rng.normal(0.0, 0.05, 4)):
            x[i] = float(v)
        assert lib.sea_step(c, x, u) == OK == lib.sea_step(ref.c, x, ur), k
        assert u[0] == ur[0] and u[0] != 0.0, k  # the accepted set from the first step on
        assert lib.sea_status(c) == lib.sea_status(ref.c) and c.tick == ref.c.tick == k + 1


def test_zero_filled_instance_works_after_set_params(sea) -> None:
    """Dead only while no _set_params succeeded: a zero-filled (static) instance needs no _init."""
    _, module = sea
    c = _raw(module)
    _dead(module, c)
    ctrl = module.new()
    assert module.lib.sea_set_params(c, ctrl.params(**{**GOOD, "ell": -1.0})) == EPARAM  # refused: still dead
    _dead(module, c)
    _woken_like_init(module, c)


def test_garbage_instance_works_after_set_params(sea) -> None:
    _, module = sea
    for fill in (np.random.default_rng(11).bytes(64), bytes([0xFF])):
        c = _raw(module, fill)
        _dead(module, c)
        _woken_like_init(module, c)


@pytest.mark.parametrize("seed", range(8))
def test_garbage_instance_is_not_silently_dead(sea, seed: int) -> None:
    _, module = sea
    rng = np.random.default_rng(seed)
    _dead(module, _raw(module, rng.bytes(64)))
    _dead(module, _raw(module, bytes([0xFF])))  # erased flash, 0xFF fill


def _refusing_defaults(sea, tmp_path: Path, change: str):
    """The sea controller with one default changed so that _init refuses it (generate never emits that)."""
    model, module = sea
    unit = dataclasses.replace(module.unit, **{change: "-0.5" + ("f" if module.unit.real == "float" else "")})
    # a unit no model lowers to, so rendered here rather than by emit (the one place the package renders)
    emission = dataclasses.replace(emit(model, HOST_BENCH), unit=unit, files=render(unit), cdef=render_cdef(unit))
    return compile_unit(emission, tmp_path)


@pytest.mark.parametrize("change", ["default_tau", "default_ell"])
def test_init_refusing_its_defaults_returns_eparam_and_stays_dead(sea, tmp_path: Path, change: str) -> None:
    module = _refusing_defaults(sea, tmp_path, change)
    ctrl = module.new()
    assert ctrl.init_rc == EPARAM
    _dead(module, ctrl.c)
    assert ctrl.set_params(**GOOD) == OK  # an accepted set wakes it at the next step
    rc, u = ctrl.step([0.01, 0.0, 0.0, 0.0])
    assert rc == OK and math.isfinite(u) and ctrl.status() == 0 and ctrl.tick == 1


@pytest.mark.parametrize("u_safe, limits, expected", [(0.5, (-1.0, 1.0), 0.5), (5.0, (-1.0, 1.0), 1.0),
                                                      (-3.0, (-2.0, math.inf), -2.0), (0.0, (0.25, 1.0), 0.25)])
def test_u_safe_is_output_on_einput_clamped(sea, u_safe: float, limits: tuple[float, float], expected: float) -> None:
    _, module = sea
    ctrl = module.new()
    assert ctrl.set_params(**{**GOOD, "u_min": limits[0], "u_max": limits[1]}, u_safe=u_safe) == OK
    rc, u = ctrl.step([math.nan, 0.0, 0.0, 0.0])
    assert rc == EINPUT and u == expected
    rc, u = ctrl.step_ref([0.0] * 4, [0.0, math.inf, 0.0, 0.0, 0.0])
    assert rc == EINPUT and u == expected


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_status_bits_of_non_finite_inputs(sea, bad: float) -> None:
    model, module = sea
    b, n = bits(module), model.n
    ctrl = module.new()
    for i in range(n):
        x = [0.0] * n
        x[i] = bad
        assert ctrl.step(x)[0] == EINPUT and ctrl.status() == b[f"X{i}"]
        assert ctrl.step_ref(x, [0.0] * (n + 1))[0] == EINPUT and ctrl.status() == b[f"X{i}"]
    for j in range(n + 1):
        r = [0.0] * (n + 1)
        r[j] = bad
        assert ctrl.step_ref([0.0] * n, r)[0] == EINPUT and ctrl.status() == b["R"]
    x = [bad] * n
    assert ctrl.step_ref(x, [bad] * (n + 1))[0] == EINPUT
    assert ctrl.status() == sum(b[f"X{i}"] for i in range(n)) | b["R"]
    assert ctrl.step([0.0] * n)[0] == OK and ctrl.status() == 0  # the bits are the last step's


def test_status_bits_of_saturation(sea) -> None:
    _, module = sea
    b = bits(module)
    ctrl = module.new()
    assert ctrl.step([1000.0, 0.0, 0.0, 0.0]) == (OK, -1.0) and ctrl.status() == b["SAT_LOW"]
    assert ctrl.step([-1000.0, 0.0, 0.0, 0.0]) == (OK, 1.0) and ctrl.status() == b["SAT_HIGH"]
    rc, u = ctrl.step([1e-6, 0.0, 0.0, 0.0])
    assert rc == OK and -1.0 < u < 1.0 and ctrl.status() == 0


def _huge(module) -> float:
    return float(np.finfo(module.dtype).max) / 2


def test_overflow_from_finite_inputs_saturates_toward_its_sign(sea) -> None:
    """z_3 = 35000 (x_3 - x*_3) overflows: v = -inf, so u saturates low (OK); the sign flips with x."""
    _, module = sea
    b, h = bits(module), _huge(module)
    ctrl = module.new()
    assert ctrl.set_params(**LINEAR) == OK
    assert ctrl.step([0.0, 0.0, h, 0.0]) == (OK, -1.0)
    assert ctrl.status() == b["OVERFLOW"] | b["SAT_LOW"]
    assert ctrl.step([0.0, 0.0, -h, 0.0]) == (OK, 1.0)
    assert ctrl.status() == b["OVERFLOW"] | b["SAT_HIGH"]


def test_overflow_without_a_finite_limit_on_its_side_is_einput(sea) -> None:
    _, module = sea
    b, h = bits(module), _huge(module)
    ctrl = module.new()
    assert ctrl.set_params(**{**LINEAR, "u_min": -math.inf, "u_max": 2.0}, u_safe=0.5) == OK
    assert ctrl.step([0.0, 0.0, h, 0.0]) == (EINPUT, 0.5)  # -inf, and no finite lower limit
    assert ctrl.status() == b["OVERFLOW"]
    assert ctrl.step([0.0, 0.0, -h, 0.0]) == (OK, 2.0)  # +inf meets the finite upper limit
    assert ctrl.status() == b["OVERFLOW"] | b["SAT_HIGH"]


def test_overflow_to_nan_has_no_sign_and_is_einput(sea) -> None:
    """k3 sig(z3) = +inf and k4 sig(z4) = -inf: inf - inf is NaN, EINPUT with the safe value."""
    _, module = sea
    b, h = bits(module), _huge(module)
    ctrl = module.new()
    assert ctrl.set_params(**LINEAR, u_safe=-0.25) == OK
    assert ctrl.step([0.0, 0.0, h, -h]) == (EINPUT, -0.25)
    assert ctrl.status() == b["OVERFLOW"]


def test_accepted_set_takes_effect_at_the_next_step(sea) -> None:
    _, module = sea
    ctrl = module.new()
    k_before = list(ctrl.c.act.k)
    assert ctrl.set_params(**{**GOOD, "K": [2.0, 8.0, 12.0, 8.0]}) == OK  # (s+2)^2 (s^2+...): Hurwitz
    assert list(ctrl.c.act.k) == k_before  # pending until a step adopts it
    ctrl.step([0.0] * 4)
    assert list(ctrl.c.act.k) == [2.0, 8.0, 12.0, 8.0]
    assert ctrl.set_params(**{**GOOD, "K": [1.0, 4.0, 6.0, -1.0]}) == EPARAM  # refused: nothing pending
    ctrl.step([0.0] * 4)
    assert list(ctrl.c.act.k) == [2.0, 8.0, 12.0, 8.0]


def test_generate_refuses_a_model_the_c_could_not_start(tmp_path: Path) -> None:
    """The refused-defaults controllers above exist only by editing the unit: load refuses them."""
    from ftcgen.errors import InputError

    with pytest.raises(InputError, match="controller.tau"):
        load_model(EXAMPLES[0], ["controller.scalar=float", "controller.tau=-0.2499999999"])
