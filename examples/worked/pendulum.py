"""Worked example 2: a motor-driven pendulum tracking a sine from two of its three states.

    python examples/worked/pendulum.py [OUT_DIR]   # C into OUT_DIR/generated (default: a temp folder)

The claim it checks: over the second half of one period of the reference, the finite-time
law (tau = -0.1) keeps the angle error below 10 urad, and at least 10 times below what linear
state feedback with the same K and ell (tau = 0) achieves, both runs ending ok. The current
is not measured: the generated C estimates it (sensors: levant). The figure goes to
docs/img/examples/pendulum.png.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

import ftcgen
from compare import HERE, IMAGES, Comparison, compare, plot

MODEL = HERE / "pendulum.yaml"
BOUND = 1e-5  # rad: the finite-time error over the second half of the run
RATIO = 10.0  # the linear law's error over the same half is at least this many times larger


def tail_error(run: ftcgen.Simulation) -> float:
    """Largest |th - th_r| over the second half of one run."""
    e = np.abs(run.y - run.r)
    return float(e[e.size // 2:].max())


def main(out: Path, png: Path = IMAGES / "pendulum.png") -> Comparison:
    """Run the example; raise SystemExit with the numbers if a claim does not hold."""
    result = compare(MODEL, out)
    ftc, lsf = tail_error(result.ftc), tail_error(result.lsf)
    plot(result, "pendulum: 0.3 + 0.2 sin(3t) rad, current estimated", ("rad", "V"), png)
    result.require_ok("pendulum")
    print(f"max |error| over the second half: {ftc:.3g} rad (finite-time), {lsf:.3g} rad (linear)")
    if not (ftc < BOUND and ftc * RATIO <= lsf):
        raise SystemExit(f"pendulum: finite-time error {ftc:.3g} rad is not below {BOUND:g} and {RATIO:g}x "
                         f"below the linear {lsf:.3g} rad")
    return result


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as tmp:
        main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tmp))
