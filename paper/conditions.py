"""What every run of `make paper` shares: the plant files, the disturbance set and the conditions of a block.

A :class:`Condition` is everything about a block of rows except the controller's
gains: which file (literal or chain coordinates), the actuator (input gain, delay),
the rate and whether the sensors and friction are on. Its :meth:`caption` is what
every table prints under its title, so no block is read without its conditions.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "paper"
FILES = {"literal": ROOT / "examples" / "sea_paper.yaml", "chain": ROOT / "sea.yaml"}

SETPOINT, TRAJECTORY = "0.5", "0.5*sin(5*t)"
DURATION = {SETPOINT: 2.0, TRAJECTORY: 4.0}

# Friction on the motor: Coulomb level F_c with a Stribeck peak of 1.5 F_c that
# decays over 0.5 rad/s, smoothed by tanh over 0.1 rad/s. The smoothing band is a
# decision for the integrator: at 1 mrad/s (the previous choice) RK4 needs more
# than 1000 substeps per 1 ms tick (h |lambda| = 227 at 10 substeps, flagged by
# ftcgen/sim/stiffness.py); at 0.1 rad/s `substeps: auto` needs 32 (64 at 10 mN m).
FRICTION = "-F_c*(1 + 0.5*exp(-(dq_m/0.5)**2))*tanh(dq_m/0.1)/m_m"
F_C = 0.005  # N m, the level of every table (the Monte Carlo draws 0 .. 10 mN m)
# Link and motor encoders of 1024 and 2048 pulses per revolution, read in quadrature.
QUANTIZE = "simulation.quantize={q_l: 1.534e-3, q_m: 7.67e-4}"
VELOCITY = "simulation.estimate_velocity={dq_l: {of: q_l, cutoff_hz: 0}, dq_m: {of: q_m, cutoff_hz: 0}}"
U_LIMIT = 1.0  # N m, the drive's command range (the paper does not state one)


def sensor_overrides(level: float = F_C) -> list[str]:
    """Friction at ``level`` N m, quantised encoders, differenced velocities."""
    return [f"parameters.F_c={level}", f"simulation.disturbance={{dq_m: {FRICTION}}}", QUANTIZE, VELOCITY]


@dataclass(frozen=True)
class Condition:
    """The conditions of one block of rows (everything but the gains)."""

    setting: str  # "literal" (the paper's eq. 15 in physical coordinates) or "chain"
    input_gain: float = 1.0
    delay_ticks: int = 0
    rate_hz: float = 1000.0
    sensors: bool = True  # friction + quantisation + differenced velocities; False: exact state, no friction
    note: str = field(default="", compare=False)

    @property
    def path(self) -> Path:
        return FILES[self.setting]

    @property
    def key(self) -> str:
        """A short file-name-safe tag."""
        parts = [self.setting, f"g{self.input_gain:g}"]
        if self.delay_ticks:
            parts.append(f"d{self.delay_ticks}")
        if self.rate_hz != 1000.0:
            parts.append(f"{self.rate_hz:g}Hz")
        if not self.sensors:
            parts.append("clean")
        return "_".join(parts).replace(".", "p")

    def overrides(self) -> list[str]:
        out = [f"controller.u_limits=[{-U_LIMIT}, {U_LIMIT}]", f"controller.rate_hz={self.rate_hz}",
               f"simulation.input_gain={self.input_gain}", f"simulation.delay_ticks={self.delay_ticks}",
               "simulation.substeps=auto",  # the stiffness guard's count for this friction
               "sensors=null"]  # full-state C; the bench's quantised, differenced measurements stand for the rig
        return out + (sensor_overrides() if self.sensors else [])

    def caption(self) -> str:
        coords = ("the paper's eq. (15) in physical coordinates" if self.setting == "literal"
                  else "chain coordinates, K from (s+1)⁴, ℓ₀ = 150")
        sensors = (f"Coulomb + Stribeck friction {F_C * 1e3:g} mN m on the motor (`{FRICTION}`), "
                   "encoders 1024/2048 ppr ×4 (1.534/0.767 mrad), velocities by backward difference, unfiltered"
                   if self.sensors else "no friction, exact state (no quantisation, no velocity estimation)")
        delay = f"{self.delay_ticks} tick" + ("s" if self.delay_ticks != 1 else "")
        return (f"Conditions: {coords}; {self.rate_hz:g} Hz, zero-order hold; input gain {self.input_gain:g} "
                f"(plant torque = {self.input_gain:g} × command); delay {delay}; command limits ±{U_LIMIT:g} N m; "
                f"{sensors}; RK4 plant, substeps auto (stiffness guard); set-point 0.5 rad over "
                f"{DURATION[SETPOINT]:g} s, trajectory 0.5 sin 5t over {DURATION[TRAJECTORY]:g} s (ISE over its "
                "last full period)." + (f" {self.note}" if self.note else ""))
