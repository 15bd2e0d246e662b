"""Torn-free parameter updates (docs/c-api.md), on the host with a real interrupt.

A POSIX interval timer (setitimer, ITIMER_REAL) raises SIGALRM as fast as the kernel
delivers it; the handler calls sea_step_ref with a fixed x and r, as a timer ISR would,
while the main loop alternates sea_set_params between two sets: A (K_A, u_limits
[-1, 1]) and B (K_B, tau_B, ell_B, u_limits [-2, 2]). At that x, A gives +1 (its law
gives 1.5, saturated), B gives -2 (its law < -2), and the two mixes that swap the
limits give 1.5 and -1, so every u names the set that produced it. Over 10^6 steps no u
may be anything but A's or B's, and the race really happened: many steps came in
while _set_params was writing the pending set. A variant that also writes the set in use
in place is caught mixing by the same driver (10^5 steps). The timer fires every 20 us;
in a virtual machine delivering a signal can cost tens of microseconds, so the 10^6
steps take about a minute there.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from conftest import EXAMPLES
from ftcgen.pipeline import generate_file

STEPS = 1_000_000
A = dict(K=[1.0, 4.0, 6.0, 4.0], tau=0.0, ell=150.0, u_min=-1.0, u_max=1.0)
B = dict(K=[81.0, 108.0, 54.0, 12.0], tau=-0.1, ell=250.0, u_min=-2.0, u_max=2.0)

DRIVER = r"""
#define _POSIX_C_SOURCE 200809L
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/time.h>
#ifdef __linux__
#include <sys/prctl.h>
#endif
#include "sea.h"
#include "timer_interrupt.h"

static sea_ctrl c;
static sea_params pa, pb;
static const sea_real X[SEA_N] = { %(x)s };
static const sea_real R[SEA_N + 1] = { 0 };
static sea_real ua, ub;
static volatile unsigned long steps, got_a, got_b, mixed, mid_write;
static volatile sea_real last_mixed;

static void on_tick(int sig)
{
    sea_real u = 0;
    int rc;
    (void)sig;
    if ((c.seq & 1u) != 0u) {
        ++mid_write; /* this interrupt hit _set_params while it wrote the pending set */
    }
    rc = sea_step_ref(&c, X, R, &u);
    ++steps;
    if (rc == SEA_OK && memcmp(&u, &ua, sizeof u) == 0) {
        ++got_a;
    } else if (rc == SEA_OK && memcmp(&u, &ub, sizeof u) == 0) {
        ++got_b;
    } else {
        ++mixed;
        last_mixed = u;
    }
}

static sea_real alone(const sea_params *p)
{
    static sea_ctrl scratch;
    sea_real u = 0;
    if (sea_init(&scratch) != SEA_OK || sea_set_params(&scratch, p) != SEA_OK
        || sea_step_ref(&scratch, X, R, &u) != SEA_OK) {
        printf("SETUP FAILED\n");
        exit(2);
    }
    return u;
}

int main(int argc, char **argv)
{
    const unsigned long target = argc > 1 ? strtoul(argv[1], NULL, 10) : 1000000ul;
    unsigned long writes = 0;
    sigset_t block;
    sea_default_params(&pa);
    pb = pa;
%(params)s
    ua = alone(&pa);
    ub = alone(&pb);
    if (sea_init(&c) != SEA_OK) {
        return 2;
    }
    start_timer_interrupt(on_tick);
    while (steps < target) {
        if (sea_set_params(&c, (writes & 1u) ? &pb : &pa) != SEA_OK) {
            return 3;
        }
        ++writes;
    }
    sigemptyset(&block);
    sigaddset(&block, SIGALRM);
    sigprocmask(SIG_BLOCK, &block, NULL);
    printf("ua=%%.17g ub=%%.17g steps=%%lu a=%%lu b=%%lu mixed=%%lu mid_write=%%lu writes=%%lu last=%%.17g\n",
           (double)ua, (double)ub, steps, got_a, got_b, mixed, mid_write, writes, (double)last_mixed);
    return 0;
}
"""


def _params_c(name: str, p: dict) -> str:
    lines = [f"    {name}.k[{i}] = (sea_real){k!r};" for i, k in enumerate(p["K"])]
    lines += [f"    {name}.{key} = (sea_real){p[key]!r};" for key in ("tau", "ell", "u_min", "u_max")]
    return "\n".join(lines)


def _state(build: Callable) -> list[float]:
    """An x where A's law gives 1.5 and B's law less than -2 (r = 0): A is linear (tau = 0) in x."""
    _, module = build(EXAMPLES[0])
    ctrl = module.new()
    inf = dict(u_min=-np.inf, u_max=np.inf)
    for direction in np.random.default_rng(2).normal(size=(2000, 4)):
        direction *= [1e-3, 1e-2, 1e-3, 1e-2]
        ctrl.set_params(**{**A, **inf})
        o_a = ctrl.step_ref(direction, np.zeros(5))[1]
        if o_a == 0:
            continue
        x = direction * (1.5 / o_a)
        ctrl.set_params(**{**B, **inf})
        o_b = ctrl.step_ref(x, np.zeros(5))[1]
        ctrl.set_params(**{**A, **inf})
        if o_b < -2.5 and abs(ctrl.step_ref(x, np.zeros(5))[1] - 1.5) < 1e-9:
            return [float(v) for v in x]
    raise AssertionError("no discriminating state found")


def _run(tmp_path: Path, x: list[float], torn: bool, steps: int) -> dict[str, float]:
    cc = shutil.which("gcc")
    if cc is None:
        pytest.skip("no gcc")
    files = generate_file(EXAMPLES[0])
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    if torn:  # the naive alternative: also write the set in use, in place
        text = (tmp_path / "sea.c").read_text()
        assert "sea_copy(&c->next, &d);" in text
        (tmp_path / "sea.c").write_text(text.replace("sea_copy(&c->next, &d);", "sea_copy(&c->act, &d); sea_copy(&c->next, &d);"))
    params = _params_c("pa", A) + "\n" + _params_c("pb", B)
    (tmp_path / "driver.c").write_text(DRIVER % {"x": ", ".join(repr(float(v)) for v in x), "params": params})
    exe = tmp_path / "driver"
    subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-I", str(tmp_path),
                    "-I", str(Path(__file__).parent), str(tmp_path / "driver.c"),
                    str(tmp_path / "sea.c"), "-lm", "-o", str(exe)], check=True, capture_output=True, text=True)
    done = subprocess.run([str(exe), str(steps)], capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stdout + done.stderr
    return {k: float(v) for k, v in re.findall(r"(\w+)=(\S+)", done.stdout)}


def test_no_step_uses_a_mix_of_two_sets(tmp_path: Path, build: Callable) -> None:
    out = _run(tmp_path, _state(build), torn=False, steps=STEPS)
    assert (out["ua"], out["ub"]) == (1.0, -2.0)
    assert out["steps"] >= STEPS and out["mixed"] == 0, out
    assert out["a"] > STEPS // 100 and out["b"] > STEPS // 100, out  # both sets were in use, often
    assert out["mid_write"] > 1000, out  # and many steps came in while _set_params wrote


def test_the_driver_catches_a_torn_update(tmp_path: Path, build: Callable) -> None:
    out = _run(tmp_path, _state(build), torn=True, steps=STEPS // 10)
    assert out["mixed"] > 0, out
    assert out["last"] not in (out["ua"], out["ub"]), out
