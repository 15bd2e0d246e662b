"""What the three worked examples share: one model run twice through the public API.

The finite-time law (the file's tau < 0) and its linear counterpart (the same K and ell with
tau = 0, which is linear state feedback) are simulated on the same plant, sensors and rate by
the generated C compiled in closed loop, and drawn on one figure.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

import ftcgen

HERE = Path(__file__).resolve().parent
IMAGES = HERE.parent.parent / "docs" / "img" / "examples"  # where the docs pages take the figures from


@dataclass(frozen=True)
class Comparison:
    """The design check of the file, the files generated from it, and the two closed-loop runs."""

    report: ftcgen.DesignReport
    generated: list[Path]
    ftc: ftcgen.Simulation
    lsf: ftcgen.Simulation

    def error(self, run: ftcgen.Simulation) -> np.ndarray:
        """|y - y_r| at every tick of a run."""
        return np.abs(run.y - run.r)

    def require_ok(self, name: str) -> None:
        """Print the design check and both verdicts; SystemExit naming ``name`` unless all are ok."""
        print(f"design check: {'ok' if self.report.ok else 'FAILED'}; verdicts: finite-time "
              f"{self.ftc.verdict.value}, linear {self.lsf.verdict.value}")
        if not (self.report.ok and self.ftc.ok and self.lsf.ok):
            raise SystemExit(f"{name}: a check or a verdict failed: {self.ftc.reason}; {self.lsf.reason}")


def compare(path: Path, out: Path, set: tuple[str, ...] = ()) -> Comparison:  # noqa: A002 - the CLI's --set
    """Check the model, generate its C into ``out``, run the C with the file's tau and with tau = 0."""
    model = ftcgen.load(path, set=list(set))
    report = ftcgen.check(model)  # the linear checks, the finite-time check and a closed-loop run
    generated = ftcgen.generate(model, out / "generated")
    linear = ftcgen.load(path, set=[*set, "controller.tau=0"])
    return Comparison(report, generated, ftcgen.simulate(model), ftcgen.simulate(linear))


def plot(result: Comparison, title: str, units: tuple[str, str], png: Path) -> Path:
    """Output and reference on top, |error| (log scale) in the middle, u below; written with Agg.

    ``units`` are those of the output and of the input, for the axis labels.
    """
    import matplotlib

    matplotlib.use("Agg")  # no display needed, whatever MPLBACKEND says
    import matplotlib.pyplot as plt

    fig, (top, mid, low) = plt.subplots(3, 1, sharex=True, figsize=(7.0, 6.5))
    top.plot(result.ftc.t, result.ftc.r, "k:", label="reference")
    for run, name, style in ((result.lsf, "linear (tau = 0)", "C1-"), (result.ftc, "finite-time", "C0-")):
        top.plot(run.t, run.y, style, label=name)
        mid.semilogy(run.t, np.maximum(result.error(run), 1e-12), style, label=name)  # 1e-12: log of exact 0
        low.plot(run.t, run.u, style, lw=0.8, label=name)
    top.set_ylabel(f"output ({units[0]})")
    mid.set_ylabel(f"|error| ({units[0]})")
    low.set_ylabel(f"input ({units[1]})")
    low.set_xlabel("t (s)")
    top.legend(loc="best", fontsize="small")
    top.set_title(title)
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=90, metadata={"Software": None})  # no version string: the file changes only with the run
    plt.close(fig)
    return png


def settle_time(t: np.ndarray, e: np.ndarray, band: float) -> float:
    """First time after which |e| stays below ``band`` (inf if it never does)."""
    outside = np.nonzero(e >= band)[0]
    if outside.size == 0:
        return float(t[0])
    last = int(outside[-1])
    return float(t[last + 1]) if last + 1 < t.size else float("inf")
