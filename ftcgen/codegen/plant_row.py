"""The per-run row of the C plant twin: every number of the true plant a run may change without a rebuild.

One row per run, ``p[]`` in C, in this order:

* the folded values (``ftcgen.symbolic.plant.folded_names``): the true parameters,
  then one multiplier per state that has a disturbance term;
* ``input_gain``, ``input_bias``, ``delay_ticks`` (the actuator between the C's u and
  the plant: input ``input_gain * u + input_bias``, from tick k + delay_ticks);
* the Gaussian measurement-noise standard deviation of every state (0: no draw).

The folded values enter the right-hand side (exact slots or generic ``p[j]``); the
rest are read once per run by ``<name>_sim_start``. The Python rows (``sim.batch``,
``sim.sweep_grid``, ``sim.montecarlo_spec``) and the C agree through this one layout.
"""

from __future__ import annotations

from dataclasses import dataclass

from ftcgen.model import Model
from ftcgen.symbolic.plant import folded_names, true_values

BENCH = ("input_gain", "input_bias", "delay_ticks")
NOISE = "noise."


@dataclass(frozen=True)
class PlantRow:
    folded: tuple[str, ...]  # parameters, then ``disturbance_scale.<state>``
    states: tuple[str, ...]

    @property
    def names(self) -> tuple[str, ...]:
        return (*self.folded, *BENCH, *(NOISE + s for s in self.states))

    @property
    def width(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        return self.names.index(name)

    @property
    def gain(self) -> int:
        return len(self.folded)

    @property
    def bias(self) -> int:
        return len(self.folded) + 1

    @property
    def delay(self) -> int:
        return len(self.folded) + 2

    @property
    def noise(self) -> int:
        return len(self.folded) + len(BENCH)


def plant_row(model: Model) -> PlantRow:
    return PlantRow(folded_names(model), model.states)


def row_values(model: Model) -> tuple[float, ...]:
    """The file's own row: its true values, actuator and noise levels."""
    sim = model.simulation
    folded = true_values(model)
    return (*(folded[k] for k in folded_names(model)), sim.input_gain, sim.input_bias, float(sim.delay_ticks),
            *(float(sim.noise.get(s, 0.0)) for s in model.states))
