"""A design loop in Python, as one would run it cell by cell in a notebook.

    python examples/notebook.py            # prints each step; writes nothing outside a temp folder

1. load the SEA model as linear state feedback (tau = 0), 2. see where its poles
are, 3. ask for the fastest Bessel pattern the 1 kHz rate allows, 4. compare the
linearised loop in python-control (optional extra `control`), 5. simulate the new
design in closed loop with the generated C, then the same gains with tau = -0.1,
6. emit the C.

Pole placement designs the tau = 0 counterpart. At the edge of what the rate
allows, the finite-time law (tau < 0) with the same gains saturates the motor
and loses the reference: keep a margin (a slower pattern, or the file's design)
when tau < 0, and let the closed-loop simulation decide.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import ftcgen

HERE = Path(__file__).resolve().parent


def _rounded(poles: object) -> list[complex]:
    return [complex(round(p.real, 1), round(p.imag, 1)) for p in poles]  # type: ignore[attr-defined]


def main() -> None:
    model = ftcgen.load(HERE.parent / "sea.yaml", set=["controller.tau=0"])

    report = ftcgen.check(model)
    print("file's design:", "ok" if report.ok else "FAILED", f"ZOH radius {report.zoh_spectral_radius:.3f}")
    for pole in report.poles:
        print(f"  pole {pole.re:9.2f}{pole.im:+9.2f}j  wn {pole.natural_frequency:7.1f} rad/s  zeta {pole.damping:.2f}")

    best = ftcgen.design(model, pattern="bessel", bandwidth="max", max_radius=0.9)
    print("fastest Bessel design at 1 kHz: K =", [round(k, 4) for k in best.K],
          f"radius {best.zoh_spectral_radius:.3f}")

    lin = ftcgen.linearize(best.model)
    try:
        import control

        plant = lin.to_statespace()
        closed = control.ss(lin.A - lin.B @ lin.Kx[None, :], lin.B, lin.C, lin.D)
        print("python-control: open-loop poles", _rounded(control.poles(plant)))
        print("python-control: closed-loop poles", _rounded(control.poles(closed)), "(the requested ones)")
    except ImportError:
        print("python-control not installed (pip install 'ftcgen[control]'): skipping the comparison")

    for tau in (0.0, -0.1):
        gains = ", ".join(repr(k) for k in best.K)
        variant = ftcgen.load(HERE.parent / "sea.yaml", set=["controller.poles=null", f"controller.K=[{gains}]",
                                                             f"controller.tau={tau}"])
        run = ftcgen.simulate(variant)
        print(f"closed loop, tau = {tau:g}: ise {run.metrics['ise']:.3g} rad^2 s, "
              f"peak |u| {run.metrics['u_peak']:.3g} N m over {run.t[-1]:.1f} s")

    with tempfile.TemporaryDirectory() as out:
        written = ftcgen.generate(best.model, out)
        print("generated:", ", ".join(p.name for p in written))


if __name__ == "__main__":
    main()
