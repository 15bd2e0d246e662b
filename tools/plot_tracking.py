"""docs/img/tracking.png: the SEA tracking 0.5 sin(5 t), the finite-time law against linear feedback.

Both runs are ``ftcgen.simulate`` of ``sea.yaml`` (the generated C in closed loop with the
true plant: 5 mN m friction on the motor, two encoders, the C's own velocity estimates),
differing only in ``controller.tau``: 0 is linear state feedback with the same K and ell.
The README shows the picture; rerun after a change of the law or of sea.yaml:

    python tools/plot_tracking.py [--out docs/img/tracking.png] [--tau -0.15]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # a file, never a window
import matplotlib.pyplot as plt  # noqa: E402

import ftcgen  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def run(tau: float) -> ftcgen.Simulation:
    """One closed-loop run of sea.yaml at ``tau``, everything else as in the file."""
    return ftcgen.simulate(ftcgen.load(ROOT / "sea.yaml", set=[f"controller.tau={tau}"]))


def label(tau: float) -> str:
    """The legend's name of a run."""
    return "linear ($\\tau = 0$)" if tau == 0 else f"finite-time ($\\tau = {tau:g}$)"


def draw(runs: dict[float, ftcgen.Simulation], out: Path) -> None:
    """Tracking error in mrad (top) and the torque the C commanded (bottom), one colour per tau."""
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7.5, 4.6), sharex=True)
    for tau, sim in runs.items():
        top.plot(sim.t, 1e3 * (sim.r - sim.y), lw=0.8,
                 label=f"{label(tau)}: ISE {sim.metrics['ise']:.2g} rad$^2$ s over the last period")
    for tau, sim in reversed(runs.items()):  # the small linear torque drawn over the chattering one
        bottom.plot(sim.t, sim.u, lw=0.6, color=f"C{list(runs).index(tau)}", label=label(tau))
    top.set_ylabel("$y_r - q_l$ (mrad)")
    top.legend(loc="lower right", fontsize=8)
    bottom.set_ylabel("$F_m$ (N m)")
    bottom.set_xlabel("t (s)")
    bottom.legend(loc="upper right", fontsize=8)
    top.set_title("sea.yaml tracking 0.5 sin(5 t) rad: 5 mN m friction, two encoders, 1 kHz", fontsize=9)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110, metadata={"Software": None})  # no version stamp: reruns give the same bytes
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "img" / "tracking.png")
    parser.add_argument("--tau", type=float, default=-0.15, help="the finite-time run's tau (default -0.15)")
    args = parser.parse_args()
    runs = {0.0: run(0.0), args.tau: run(args.tau)}
    draw(runs, args.out)
    for tau, sim in runs.items():
        print(f"tau = {tau:g}: ise {sim.metrics['ise']:.3g} rad^2 s, u_peak {sim.metrics['u_peak']:.3g} N m")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
