"""Worked example 1: a mass-spring-damper brought to a set-point, finite-time against linear.

    python examples/worked/msd.py [OUT_DIR]   # C into OUT_DIR/generated (default: a temp folder)

The claim it checks: the finite-time law (tau = -0.2) drives the position error below 1 um
at least 1.5 times sooner than linear state feedback with the same K and ell (tau = 0), and
both runs end with the verdict ok. The figure goes to docs/img/examples/msd.png.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from compare import HERE, IMAGES, Comparison, compare, plot, settle_time

MODEL = HERE / "msd.yaml"
BAND = 1e-6  # m: "settled" means |x - x_r| stays below 1 um
SPEEDUP = 1.5  # the finite-time run must settle into BAND at least this many times sooner


def main(out: Path, png: Path = IMAGES / "msd.png") -> Comparison:
    """Run the example; raise SystemExit with the numbers if a claim does not hold."""
    result = compare(MODEL, out)
    ftc = settle_time(result.ftc.t, result.error(result.ftc), BAND)
    lsf = settle_time(result.lsf.t, result.error(result.lsf), BAND)
    plot(result, "mass-spring-damper: set-point 0.1 m from rest", ("m", "N"), png)
    result.require_ok("msd")
    print(f"|error| < {BAND:g} m from t = {ftc:.3f} s (finite-time) and {lsf:.3f} s (linear)")
    if not ftc * SPEEDUP <= lsf:
        raise SystemExit(f"msd: finite-time settles at {ftc:.3f} s, not {SPEEDUP}x sooner than {lsf:.3f} s")
    return result


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as tmp:
        main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tmp))
