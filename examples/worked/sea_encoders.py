"""Worked example 3: the series elastic actuator on two quantised encoders, with friction.

    python examples/worked/sea_encoders.py [OUT_DIR]   # C into OUT_DIR/generated (default: a temp folder)

The claim it checks: over one period of 0.5 sin(5t) rad, with both positions quantised to
their encoder's count and 5 mN m of motor friction the model does not know, the finite-time
law (tau = -0.1) keeps the link error below 3 mrad (two link counts) over the second half and
its integral of the squared error at least 20 times below linear state feedback with the same
K and ell (tau = 0), both runs ending ok. The figure goes to docs/img/examples/sea_encoders.png.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

from compare import HERE, IMAGES, Comparison, compare, plot

MODEL = HERE / "sea_encoders.yaml"
BOUND = 3e-3  # rad: the finite-time link error over the second half of the run
RATIO = 20.0  # the linear law's ISE is at least this many times the finite-time one


def main(out: Path, png: Path = IMAGES / "sea_encoders.png") -> Comparison:
    """Run the example; raise SystemExit with the numbers if a claim does not hold."""
    result = compare(MODEL, out)
    e = result.error(result.ftc)
    tail = float(e[e.size // 2:].max())
    ftc, lsf = result.ftc.metrics["ise"], result.lsf.metrics["ise"]
    plot(result, "SEA: 0.5 sin(5t) rad from two encoders, with friction", ("rad", "N m"), png)
    result.require_ok("sea_encoders")
    print(f"ISE {ftc:.3g} rad^2 s (finite-time), {lsf:.3g} rad^2 s (linear); "
          f"finite-time max |error| over the second half {tail:.3g} rad")
    if not (tail < BOUND and np.isfinite(lsf) and ftc * RATIO <= lsf):
        raise SystemExit(f"sea_encoders: tail error {tail:.3g} rad (bound {BOUND:g}), ISE {ftc:.3g} "
                         f"not {RATIO:g}x below {lsf:.3g}")
    return result


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as tmp:
        main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tmp))
