"""Processor-in-the-loop: the generated controller on QEMU mps2-an386 (Cortex-M4F).

A closed loop is recorded on the host bench (cffi build of the same C, NumPy plant);
its measured states are replayed on the target and every u must match the host's:
float to 1e-5 relative, double to 1e-12, each with an absolute floor of that
tolerance times the run's peak |u| (libm differs between newlib and glibc).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fwutil import FAST, QEMU, RECURRENCE, ROOT, generated, host_cc, need, sources
from ftcgen.firmware import pil, worstcase
from ftcgen.firmware.host import record_loop

SEA = ROOT / "sea.yaml"
FLEX = ROOT / "examples" / "flexible_joint.yaml"
DINT = ROOT / "examples" / "double_integrator.yaml"
RTOL = {"float": 1e-5, "double": 1e-12}
TICKS = 200
NEAR_2_32 = 2**32 - TICKS // 2  # the loop crosses the 32-bit boundary of the tick

CASES = [
    # (model, scalar, start tick, use _step_ref)
    (SEA, "float", 0, False),
    (SEA, "double", 0, False),
    (FLEX, "float", 0, False),
    (FLEX, "double", 0, False),
    (DINT, "float", 0, False),
    (SEA, "float", 0, True),
    (SEA, "double", 0, True),
    (SEA, "float", NEAR_2_32, False),
    (SEA, "double", NEAR_2_32, False),
    (FLEX, "float", NEAR_2_32, True),
]
IDS = [f"{m.stem}-{s}" + (f"-tick{t}" if t else "") + ("-step_ref" if ref else "")
       for m, s, t, ref in CASES]


@pytest.fixture(scope="module")
def gen(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("gen")


def assert_close(target: np.ndarray, host: np.ndarray, rtol: float) -> None:
    host64, target64 = host.astype(np.float64), target.astype(np.float64)
    denom = np.maximum(np.abs(host64), np.max(np.abs(host64)))
    err = np.abs(target64 - host64) / np.where(denom == 0, 1.0, denom)
    worst = int(np.argmax(err))
    assert err[worst] <= rtol, (f"tick {worst}: target {target64[worst]!r}, host {host64[worst]!r}, "
                                f"relative error {err[worst]:.3g} > {rtol:g}")


@pytest.mark.parametrize("model_path,scalar,start,step_ref", CASES, ids=IDS)
def test_pil_matches_host(model_path: Path, scalar: str, start: int, step_ref: bool, gen: Path,
                          tmp_path: Path) -> None:
    need(QEMU, newlib=True)
    host_cc()
    model, unit, c_file = sources(model_path, scalar, (), gen)
    rec = record_loop(generated(model_path, scalar, (), gen), tmp_path / "host", TICKS, start, step_ref)
    assert np.all(np.isfinite(rec.u)) and np.max(np.abs(rec.u)) > 0
    res = pil.pil(c_file, unit.name, rec.x, tmp_path / "pil", r=rec.r,
                 start_tick=start if start else None)
    assert res.u.dtype == rec.u.dtype
    assert res.codes.tolist() == rec.rc.tolist()
    assert_close(res.u, rec.u, RTOL[scalar])


def test_pil_reports_stack_peak(gen: Path, tmp_path: Path) -> None:
    need(QEMU, newlib=True)
    model, unit, c_file = sources(SEA, "float", (), gen)
    x = np.zeros((3, model.n), np.float32)
    res = pil.pil(c_file, unit.name, x, tmp_path, defines=("PIL_STACK_PROBE",))
    assert res.stack_peak is not None and 0 < res.stack_peak < 8192


def test_block_count_equals_instruction_count(gen: Path, tmp_path: Path) -> None:
    """trace_steps counts per translation block (fast) exactly as one instruction per block does."""
    need(QEMU, newlib=True)
    host_cc()
    model, unit, c_file = sources(SEA, "float", (FAST, RECURRENCE), gen)
    rec = record_loop(generated(SEA, "float", (FAST, RECURRENCE), gen), tmp_path / "host", 40)
    kinds, x_adv, rel = worstcase.adversarial_rows(model.n, np.float32)
    for tag, x, flags in (("loop", rec.x, None), ("adversarial", x_adv, rel)):
        (tmp_path / tag).mkdir()
        data = pil.write_pil_data(tmp_path / tag / "pil_data.h", x, rel=flags)
        elf = pil.build_pil(c_file, unit.name, data, tmp_path / tag)
        blocks = pil.trace_steps(elf, tmp_path / tag / "tb.log")
        single = pil.trace_steps(elf, tmp_path / tag / "insn.log", per_insn=True)
        assert len(blocks) == len(x) and blocks == single, tag


@pytest.mark.parametrize("scalar", ["float", "double"])
def test_adversarial_inputs_on_target_match_host(scalar: str, gen: Path, tmp_path: Path) -> None:
    """The x* + error ticks (PIL_HAVE_REL) and the non-finite ticks agree between QEMU and the host."""
    need(QEMU, newlib=True)
    host_cc()
    model, unit, c_file = sources(SEA, scalar, (), gen)
    dtype = np.float32 if scalar == "float" else np.float64
    kinds, x, rel = worstcase.adversarial_rows(model.n, dtype)
    target = pil.pil(c_file, unit.name, x, tmp_path / "pil", rel=rel)
    host = pil.pil(c_file, unit.name, x, tmp_path / "host", rel=rel, host=True)
    assert target.codes.tolist() == host.codes.tolist()
    finite = np.isfinite(x).all(axis=1)
    assert (target.codes[finite & (rel == 1)] == 0).all()  # zero and subnormal errors: OK
    assert (target.codes[~finite] != 0).all()  # NaN or Inf in x: EINPUT
    assert_close(target.u, host.u, RTOL[scalar])


PENDULUM = ROOT / "examples" / "pendulum_drive.yaml"
LEVANT = ("sensors.estimator=levant", "sensors.cutoff_hz=null", "sensors.lipschitz={q_l: 1000, q_m: 10000}")
COUNTS = "sensors.counts_per_unit={q_l: 651.8986469044033, q_m: 1303.7972938088067}"  # 4096, 8192 counts a turn
MEAS_CASES = [
    # (model, scalar, overrides, use _step_meas_ref): encoder-only, the rows are y (docs/mathematics.md, the estimator)
    (SEA, "float", (), False),
    (SEA, "double", (), False),
    (SEA, "float", (), True),
    (SEA, "float", LEVANT, False),
    # The pendulum in double only: its current estimate (D_w - phi_2) / g_2 subtracts two terms
    # near 100 A of equivalent scale, so one ulp of newlib's sinf against glibc's reaches the
    # float u at 2e-5 relative, past the float tolerance; sea covers the float build.
    (PENDULUM, "double", (), False),
    (PENDULUM, "double", ("controller.spow=fast",), True),
    # integer encoders: _step_meas rounds y to counts on the target as the host's _step_counts was given them
    (SEA, "float", (COUNTS,), False),
]
MEAS_IDS = [f"{m.stem}-{s}" + ("-levant" if ov == LEVANT else "-counts" if ov == (COUNTS,) else "-fastpow" if ov else "")
            + ("-step_meas_ref" if ref else "") for m, s, ov, ref in MEAS_CASES]


@pytest.mark.parametrize("model_path,scalar,overrides,step_ref", MEAS_CASES, ids=MEAS_IDS)
def test_pil_step_meas_matches_host(model_path: Path, scalar: str, overrides: tuple[str, ...], step_ref: bool,
                                    gen: Path, tmp_path: Path) -> None:
    """The encoder-only loop: y replayed through _step_meas on the target gives the host's u."""
    need(QEMU, newlib=True)
    host_cc()
    model, unit, c_file = sources(model_path, scalar, overrides, gen)
    rec = record_loop(generated(model_path, scalar, overrides, gen), tmp_path / "host", TICKS, 0, step_ref, meas=True)
    assert model.sensors is not None and rec.x.shape == (TICKS, len(model.sensors.measured))
    assert np.all(np.isfinite(rec.u)) and np.max(np.abs(rec.u)) > 0
    res = pil.pil(c_file, unit.name, rec.x, tmp_path / "pil", r=rec.r, meas=True)
    assert res.codes.tolist() == rec.rc.tolist()
    assert_close(res.u, rec.u, RTOL[scalar])


@pytest.mark.parametrize("scalar, step_ref", [("float", False), ("double", True)])
def test_pil_step_counts_matches_host(scalar: str, step_ref: bool, gen: Path, tmp_path: Path) -> None:
    """Integer encoders: the host's int32 counts replayed through _step_counts (_ref) on the target give its u."""
    need(QEMU, newlib=True)
    host_cc()
    overrides = (COUNTS, *LEVANT) if step_ref else (COUNTS,)
    model, unit, c_file = sources(SEA, scalar, overrides, gen)
    rec = record_loop(generated(SEA, scalar, overrides, gen), tmp_path / "host", TICKS, 0, step_ref, meas=True)
    assert rec.counts is not None and rec.counts.shape == (TICKS, 2) and np.ptp(rec.counts[:, 0]) > 0
    rows = rec.counts.astype(rec.x.dtype)
    assert np.array_equal(rows.astype(np.int64), rec.counts)  # whole counts, exactly representable
    res = pil.pil(c_file, unit.name, rows, tmp_path / "pil", r=rec.r, meas=True, defines=["PIL_COUNTS"])
    assert res.codes.tolist() == rec.rc.tolist()
    assert_close(res.u, rec.u, RTOL[scalar])


def test_pil_step_meas_refuses_a_full_state_controller(gen: Path, tmp_path: Path) -> None:
    model, unit, c_file = sources(FLEX, "float", (), gen)
    with pytest.raises(pil.FirmwareError, match="no sensors"):
        pil.pil(c_file, unit.name, np.zeros((2, 2), dtype=np.float32), tmp_path, meas=True)


@pytest.mark.parametrize("spow", ["fast", "fast16"])
def test_integer_power_step_is_bit_identical_on_target(spow: str, gen: Path, tmp_path: Path) -> None:
    """Float spow: fast / fast16 with trig: recurrence call no libm at all, so the step on the target
    gives the host's u bit for bit: the integer-form power included, here over 4,000 states whose
    errors span 2^-40 .. 2^-10 (each of the law's four exponents on every one) and the adversarial rows."""
    need(QEMU, newlib=True)
    host_cc()
    overrides = (f"controller.spow={spow}", RECURRENCE)
    model, unit, c_file = sources(SEA, "float", overrides, gen)
    rng = np.random.default_rng(22)
    x = (np.exp2(rng.uniform(-40, -10, (4000, model.n))) * rng.choice([-1.0, 1.0], (4000, model.n)))
    x = x.astype(np.float32)
    target = pil.pil(c_file, unit.name, x, tmp_path / "pil")
    host = pil.pil(c_file, unit.name, x, tmp_path / "host", host=True)
    assert target.codes.tolist() == host.codes.tolist() and (target.codes == 0).all()
    assert np.array_equal(target.u.view(np.uint32), host.u.view(np.uint32))
    assert np.mean(np.abs(host.u) < 0.99) > 0.5  # mostly unsaturated: u carries the powers' bits
    kinds, xa, rel = worstcase.adversarial_rows(model.n, np.float32)
    target = pil.pil(c_file, unit.name, xa, tmp_path / "pil_adv", rel=rel)
    host = pil.pil(c_file, unit.name, xa, tmp_path / "host_adv", rel=rel, host=True)
    assert target.codes.tolist() == host.codes.tolist()
    assert np.array_equal(target.u.view(np.uint32), host.u.view(np.uint32))
