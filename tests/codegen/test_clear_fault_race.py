"""``_clear_fault`` from thread context while the steps run in an interrupt (docs/c-api.md, drive features).

As ``test_torn_free.py`` does for ``_set_params``: a POSIX interval timer raises SIGALRM
every 20 us and its handler calls ``sea_step_ref`` with a fixed x whose |e| is far over the
trip's limit (time 0: the trip latches on the first step it counts), while the main loop
calls ``sea_clear_fault`` without pause. Every step must return OK with the law's own u (the
step that carries out a request) or EFAULT with u_safe, and no more OK steps than requests;
after the race a last request re-arms the trip exactly once: OK, then EFAULT.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from conftest import ROOT
from ftcgen.pipeline import generate_file, load_model

STEPS = 200_000

DRIVER = r"""
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/time.h>
#include "sea.h"
#include "timer_interrupt.h"

static sea_ctrl c;
static const sea_real X[SEA_N] = { 0.25, 0.0, 0.25, 0.0 };
static const sea_real R[SEA_N + 1] = { 0 };
static sea_real ulaw, usafe;
static volatile unsigned long steps, ok, fault, bad;

static void on_tick(int sig)
{
    sea_real u = 0;
    int rc;
    (void)sig;
    rc = sea_step_ref(&c, X, R, &u);
    ++steps;
    if (rc == SEA_OK && memcmp(&u, &ulaw, sizeof u) == 0) {
        ++ok;
    } else if (rc == SEA_EFAULT && memcmp(&u, &usafe, sizeof u) == 0) {
        ++fault;
    } else {
        ++bad;
    }
}

int main(int argc, char **argv)
{
    const unsigned long target = strtoul(argv[1], NULL, 10);
    unsigned long clears = 0;
    sigset_t block;
    sea_params p;
    sea_real u0 = 0, u1 = 0;
    int rc0, rc1;
    if (argc != 2 || sea_init(&c) != SEA_OK) {
        return 2;
    }
    sea_default_params(&p);
    p.fe_limit = (sea_real)HUGE_VAL; /* never trips: the law's own u at X */
    if (sea_set_params(&c, &p) != SEA_OK || sea_step_ref(&c, X, R, &ulaw) != SEA_OK) {
        return 2;
    }
    usafe = c.act.u_safe;
    if (sea_init(&c) != SEA_OK || memcmp(&ulaw, &usafe, sizeof ulaw) == 0) {
        return 2;
    }
    start_timer_interrupt(on_tick);
    while (steps < target) {
        if (sea_clear_fault(&c) != SEA_OK) {
            return 3;
        }
        ++clears;
    }
    sigemptyset(&block);
    sigaddset(&block, SIGALRM);
    sigprocmask(SIG_BLOCK, &block, NULL);
    (void)sea_step_ref(&c, X, R, &u0); /* settle: whatever request was pending is carried out */
    (void)sea_step_ref(&c, X, R, &u0);
    (void)sea_clear_fault(&c);
    rc0 = sea_step_ref(&c, X, R, &u0);
    rc1 = sea_step_ref(&c, X, R, &u1);
    printf("steps=%lu ok=%lu fault=%lu bad=%lu clears=%lu rc0=%d same0=%d rc1=%d same1=%d\n", steps, ok, fault, bad,
           clears, rc0, memcmp(&u0, &ulaw, sizeof u0) == 0, rc1, memcmp(&u1, &usafe, sizeof u1) == 0);
    return 0;
}
"""


def test_clear_fault_races_the_steps_cleanly(tmp_path: Path) -> None:
    cc = shutil.which("gcc")
    if cc is None:
        pytest.skip("no gcc")
    model = ROOT / "sea.yaml"
    sets = ["sensors=null", "controller.following_error={limit: 0.001, time: 0}"]
    assert load_model(model, sets).controller.following_error is not None
    for name, text in generate_file(model, sets).items():
        (tmp_path / name).write_text(text)
    (tmp_path / "driver.c").write_text(DRIVER)
    exe = tmp_path / "driver"
    subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-I", str(tmp_path),
                    "-I", str(Path(__file__).parent), str(tmp_path / "driver.c"),
                    str(tmp_path / "sea.c"), "-lm", "-o", str(exe)], check=True, capture_output=True, text=True)
    done = subprocess.run([str(exe), str(STEPS)], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    out = {k: int(v) for k, v in re.findall(r"(\w+)=(-?\d+)", done.stdout)}
    assert out["steps"] >= STEPS and out["bad"] == 0, out
    assert 0 < out["ok"] <= out["clears"] and out["fault"] > 0, out  # requests carried out, and trips re-armed
    assert (out["rc0"], out["same0"], out["rc1"], out["same1"]) == (0, 1, 3, 1), out
