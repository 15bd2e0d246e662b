"""``check`` and ``design`` judge the loop that runs: the linear check plus a short closed-loop run.

The linear check of :mod:`ftcgen.designs.check` analyses the sampled loop as it runs
(estimators, delay, input gain), but it cannot see what is not linear: the output
limits, quantisation, noise, friction, the finite-time law's fractional powers away
from the origin. So "design check passed" also needs one closed-loop run of the file
(the generated C against the true plant of ``simulation:``, exactly what ``ftcgen
simulate`` runs) whose verdict (:mod:`ftcgen.sim.verdict`) is ``ok``.

This sits above ``ftcgen.designs`` and ``ftcgen.sim`` (which may not import each
other): ``design`` takes the run as a callable (:func:`run_judgement`), the CLI, the
API and the HTML report assemble the two here. docs/checks.md explains it for users.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from ftcgen.designs.check import DesignReport, check_design
from ftcgen.model import Law, Model, ReferenceKind
from ftcgen.sim.simulate import run_judgement as judged_trace, simulate_model

__all__ = ["closed_loop_run", "checked", "run_judgement"]


def _ftc(model: Model) -> Model:
    """The model with the bench running the FTC: check judges the file's gains, not a baseline law."""
    if model.baseline.law is Law.FTC:
        return model
    return dataclasses.replace(model, baseline=dataclasses.replace(model.baseline, law=Law.FTC))


def closed_loop_run(model: Model) -> dict[str, Any] | None:
    """The verdict of the file's closed loop as ``simulate`` runs it (the FTC), or None without a reference.

    A run whose true state stops being finite ends there and is ``diverged``
    (``ftcgen.sim.verdict``), like any other verdict: a value, not an exception.
    """
    if model.reference.kind is ReferenceKind.EXTERNAL:
        return None  # nothing to run: the reference arrives at run time
    model = _ftc(model)
    duration = model.simulation.duration
    found = judged_trace(model, simulate_model(model))
    return {"duration": duration, "verdict": found.verdict.value, "reason": found.reason, "ok": found.ok}


def checked(model: Model) -> DesignReport:
    """``check_design`` with the closed-loop run: ``ok`` only if the linear checks hold and the run is ``ok``."""
    report = check_design(model)
    run = closed_loop_run(model)
    if run is None:
        messages = [*report.messages, "the reference is external, so there is no closed-loop run to judge"]
        return dataclasses.replace(report, messages=messages)
    messages = list(report.messages)
    if not run["ok"]:
        linear = "the linear checks hold" if report.linear_ok else "the linear checks fail too"
        messages.append(f"the closed-loop run of the file is {run['verdict']}, not ok ({linear}): slow the design "
                        "(ftcgen design --bandwidth max judges each candidate's run) or widen u_limits")
    return dataclasses.replace(report, ok=report.linear_ok and bool(run["ok"]), run=run, messages=messages)


def run_judgement(model: Model) -> tuple[bool, str]:
    """(the closed-loop run of ``model`` is ok, ``'<verdict> (<reason>)'``): ``ftcgen design``'s judge.

    ``ftcgen design`` calls this on every candidate K; an external reference has no
    run, so nothing to object to.
    """
    run = closed_loop_run(model)
    if run is None:
        return True, "not run (the reference is external)"
    return bool(run["ok"]), f"{run['verdict']} ({run['reason']})"
