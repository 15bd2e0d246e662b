"""The command line as a process: plot formats, the environment, stdout that fails, signals.

Each class is driven by hypothesis over what varies (the format, the environment, the
command, the moment a signal arrives), bounded in examples, against a real child
process where the behaviour is the process's (exit code, stderr, what is left on disk).
The exit codes and their lines are the ones docs/cli.md promises.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ftcgen.cli import main
from ftcgen.errors import InputError
from ftcgen.sim.plots import check_plot_target, plot_formats, pyplot, save_figure

ROOT = Path(__file__).resolve().parent.parent
SEA = ROOT / "sea.yaml"
SEA_FILES = {"sea.h", "sea.c", "sea.cmake", "sea.mk"}
DEGREES = """name: di
states: [x1, x2]
input: u
dynamics: {x1: x2, x2: u}
reference: 0.5*sin(2*t)
units: {x1: "°", x2: "°/s", u: "°/s^2"}
controller: {poles: [-5, -5], tau: -0.1, ell: 4, rate_hz: 1000, u_limits: [-1000, 1000]}  # no verdict: u never at a limit
simulation: {duration: 0.2}
"""
SLOW = settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow],
                derandomize=True)


def _env(**changes: str | None) -> dict[str, str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    for key, value in changes.items():
        if value is None:
            env.pop(key, None)
        else:
            env[key] = value
    return env


def _child(argv: list[str], **kwargs: object) -> subprocess.Popen[bytes]:
    return subprocess.Popen([sys.executable, "-m", "ftcgen", *argv], **kwargs)  # type: ignore[call-overload]


def _no_traceback(err: str) -> None:
    assert "Traceback" not in err and "Exception ignored" not in err and "internal error" not in err, err


# ------------------------------------------------------------------ 1. plot formats


def _figure() -> object:
    fig = pyplot().figure(figsize=(2, 1.5))
    ax = fig.gca()
    ax.plot([0.0, 1.0, 2.0], [1.0, -1.0, 0.5], label="x1 [°]")
    ax.set_xlabel("t (s)")
    ax.legend()
    return fig


@settings(max_examples=20, deadline=None)
@given(fmt=st.sampled_from(sorted(plot_formats())))
def test_every_format_matplotlib_writes_is_written_the_same_twice(fmt: str) -> None:
    year = str(datetime.now(timezone.utc).year).encode()
    with tempfile.TemporaryDirectory() as tmp:
        first, second = Path(tmp, "a"), Path(tmp, "b")
        first.mkdir(), second.mkdir()
        if fmt == "pgf" and shutil.which(pyplot().rcParams["pgf.texsystem"]) is None:
            with pytest.raises(InputError, match="needs .*LaTeX"):
                check_plot_target(first / "r.pgf")
            return
        blobs = [save_figure(_figure(), first / f"r.{fmt}").read_bytes()]
        if fmt in ("pdf", "ps", "eps", "svg", "svgz"):
            time.sleep(1.1)  # a time stamp (to the second) would differ
        blobs.append(save_figure(_figure(), second / f"r.{fmt}").read_bytes())
    assert blobs[0], fmt
    assert blobs[0] == blobs[1], f"{fmt}: the file depends on when it was written"
    if fmt in ("pdf", "ps", "eps", "svg"):
        assert year not in blobs[0], f"{fmt}: a date is stamped in"


def _plot_argv(command: str, model: Path, target: Path) -> list[str]:
    if command == "simulate":
        return ["simulate", str(model), "--plot", str(target)]
    if command == "sweep":
        return ["sweep", str(model), "--grid", "controller.tau=-0.1,0", "--grid", "controller.ell=100,200",
                "--plot", str(target)]
    return ["montecarlo", str(model), "--vary", "simulation.parameters.k=0.1:0.2", "--samples", "4",
            "--plot", str(target)]


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(command=st.sampled_from(["simulate", "sweep", "montecarlo"]),
       suffix=st.text("abcdefghijklmnopqrstuvwxyz0123456789_", max_size=6))
def test_an_unknown_plot_format_is_refused_before_the_run(command: str, suffix: str,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    if suffix.lower() in plot_formats():
        suffix += "x9"
    with tempfile.TemporaryDirectory() as tmp:
        target = Path(tmp, f"r.{suffix}" if suffix else "r")
        start = time.process_time()
        rc = main(_plot_argv(command, SEA, target))
        seconds = time.process_time() - start
        err = capsys.readouterr().err.splitlines()
        assert rc == 2 and len(err) == 1, err
        assert "--plot" in err[0] and "image format is one of" in err[0] and "svg" in err[0], err
        assert seconds < 5, f"{command} ran ({seconds:.1f} s CPU) before refusing the format"
        assert os.listdir(tmp) == []


def test_simulate_writes_an_svg_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    model = tmp_path / "di.yaml"
    model.write_text(DEGREES, encoding="utf-8")
    rc = main(["simulate", str(model), "--plot", str(tmp_path / "r.svg")])
    assert rc == 0, capsys.readouterr().err
    text = (tmp_path / "r.svg").read_text()
    assert text.lstrip().startswith("<?xml") and "<svg" in text and "<dc:date>" not in text


# ------------------------------------------------------------------ 2. the environment


def _full_tmpdir_argv(tmp: Path, argv: list[str]) -> list[str]:
    """``argv`` under a TMPDIR on a full 64 KiB tmpfs of its own mount namespace (root or not)."""
    full = tmp / "full"
    full.mkdir()
    script = 'mount -t tmpfs -o size=64k tmpfs "$0" && { cat /dev/zero > "$0/fill" 2>/dev/null; TMPDIR="$0" exec "$@"; }'
    return ["unshare", "--mount", "--map-root-user", "sh", "-c", script, str(full), *argv]


BROKEN_TOOLS = {"CC=false": {"CC": "false"}, "CC blank": {"CC": ""}, "CC missing": {"CC": "/nonexistent/cc"},
                "CC fails on flags": {"CC": "sh"}, "CC=true": {"CC": "true"}, "CC=echo": {"CC": "echo"},
                "TMPDIR full": {}}


@pytest.mark.parametrize("cc, why", [("true", "writes no object file"), ("echo", "writes no object file"),
                                     ("/bin/true", "writes no object file"), ("gcc\n-v", "prints messages")])
def test_a_compiler_that_writes_nothing_is_exit_2_before_the_run(cc: str, why: str, tmp_path: Path) -> None:
    """A CC that exits 0 without an object file used to end in an ImportError (exit 3) when the module was
    loaded; one that talks on a clean file (``gcc -v``) poured 90 lines into the one-line promise."""
    model = tmp_path / "di.yaml"
    model.write_text(DEGREES, encoding="utf-8")
    for command in (["check"], ["simulate"]):
        done = subprocess.run([sys.executable, "-m", "ftcgen", *command, str(model)], capture_output=True, text=True,
                              timeout=300, env=_env(CC=cc))
        _no_traceback(done.stderr)
        assert done.returncode == 2 and done.stderr.count("\n") == 1, (cc, command, done.stderr)
        assert why in done.stderr, done.stderr


@SLOW
@given(case=st.sampled_from(sorted(BROKEN_TOOLS)), command=st.sampled_from(["simulate", "sweep"]))
def test_a_missing_or_failing_compiler_or_tmpdir_is_exit_2(case: str, command: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        model = Path(tmp, "di.yaml")
        model.write_text(DEGREES, encoding="utf-8")
        argv = [sys.executable, "-m", "ftcgen", *_plot_argv(command, model, Path(tmp, "r.png"))[:-2]]
        if case == "TMPDIR full":
            argv = _full_tmpdir_argv(Path(tmp), argv)
        done = subprocess.run(argv, capture_output=True, text=True, timeout=300, env=_env(**BROKEN_TOOLS[case]))
    lines = done.stderr.splitlines()
    _no_traceback(done.stderr)
    assert done.returncode == 2 and len(lines) == 1, (case, done.returncode, done.stderr)
    assert lines[0].startswith(str(model)) and ("CC" in lines[0] or "No space" in lines[0]), lines[0]


ENCODINGS = {"ascii": {"PYTHONIOENCODING": "ascii"}, "C locale": {"LC_ALL": "C", "LANG": None},
             "C locale, no UTF-8 mode": {"LC_ALL": "C", "LANG": None, "PYTHONUTF8": "0", "PYTHONIOENCODING": "ascii"},
             "latin-1": {"PYTHONIOENCODING": "latin-1"}}


@SLOW
@given(case=st.sampled_from(sorted(ENCODINGS)), name=st.sampled_from(["é", "ü-out", "日本", "plain"]))
def test_ascii_only_output_and_non_ascii_paths_still_work(case: str, name: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        model = Path(tmp, "di.yaml")
        model.write_text(DEGREES, encoding="utf-8")
        out = Path(tmp, name)
        done = subprocess.run([sys.executable, "-m", "ftcgen", "generate", str(model), "-o", str(out)],
                              capture_output=True, timeout=300, env=_env(**ENCODINGS[case]))
        files = set(os.listdir(out)) if out.is_dir() else set()
    _no_traceback(done.stderr.decode("utf-8", "replace"))
    assert done.returncode == 0, (case, name, done.stderr)
    assert files == {"di.h", "di.c", "di.cmake", "di.mk"}, files
    assert len(done.stdout.splitlines()) == 4 and all(b"di." in line for line in done.stdout.splitlines())
    if "PYTHONIOENCODING" in ENCODINGS[case] and ENCODINGS[case]["PYTHONIOENCODING"] == "ascii":
        done.stdout.decode("ascii")  # escaped, not an encoding error


@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(encoding=st.sampled_from(["ascii", "ascii:strict", "cp437"]))
def test_a_unit_the_output_encoding_cannot_show_is_escaped(encoding: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        model = Path(tmp, "di.yaml")
        model.write_text(DEGREES, encoding="utf-8")
        done = subprocess.run([sys.executable, "-m", "ftcgen", "simulate", str(model)], capture_output=True,
                              timeout=300, env=_env(PYTHONIOENCODING=encoding))
    _no_traceback(done.stderr.decode("ascii", "replace"))
    assert done.returncode == 0, done.stderr
    text = done.stdout.decode(encoding.split(":")[0])
    assert "\\xb0" in text or "°" in text, text  # cp437 has the degree sign; ASCII shows it escaped
    assert "\\xb0" in text or encoding == "cp437", text


# ------------------------------------------------------------------ 3. stdout that fails

STDOUT_COMMANDS = [["--help"], ["--version"], ["schema"], ["schema", "--path"], ["check", str(SEA)],
                   ["check", str(SEA), "--json"], ["generate", "--help"]]


def _close_stdout() -> None:
    os.close(1)  # in the child before exec: `ftcgen ... >&-`


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
@given(argv=st.sampled_from(STDOUT_COMMANDS), closed=st.booleans())
def test_a_full_or_closed_stdout_is_an_error_with_one_line(argv: list[str], closed: bool) -> None:
    with open("/dev/full", "wb") as full:
        done = subprocess.run([sys.executable, "-m", "ftcgen", *argv], stdout=full, stderr=subprocess.PIPE,
                              text=True, timeout=300, env=_env(), preexec_fn=_close_stdout if closed else None)
    _no_traceback(done.stderr)
    why = "Bad file descriptor" if closed else "No space left on device"
    assert done.returncode == 2, (argv, done.returncode, done.stderr)
    assert done.stderr.splitlines() == [f"ftcgen: standard output: write failed: {why}"], done.stderr


@SLOW
@given(argv=st.sampled_from(STDOUT_COMMANDS))
def test_a_closed_pipe_ends_quietly_as_sigpipe_would(argv: list[str]) -> None:
    child = _child(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=_env())
    child.stdout.close()  # the reader is gone before the first byte (`| head -c0`)
    err = child.stderr.read().decode()
    rc = child.wait(timeout=300)
    assert rc == 128 + signal.SIGPIPE and err == "", (argv, rc, err)


# ------------------------------------------------------------------ 4. signals at any moment


def _handlers_installed(pid: int, timeout: float = 120.0) -> None:
    """Wait until the child catches SIGTERM (bit 15 of SigCgt): ftcgen itself is running from here."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            status = Path(f"/proc/{pid}/status").read_text()
        except FileNotFoundError:
            return  # already exited
        caught = int(re.search(r"SigCgt:\s*([0-9a-f]+)", status).group(1), 16)  # type: ignore[union-attr]
        if caught & (1 << (signal.SIGTERM - 1)):
            return
        time.sleep(0.005)
    raise AssertionError("ftcgen never installed its signal handlers")


_SIGNAL_NAMES = {signal.SIGINT: "SIGINT", signal.SIGTERM: "SIGTERM"}


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(after_output=st.booleans(), delay=st.floats(0.0, 4.0), gaps=st.lists(st.floats(0.0, 0.15), max_size=2),
       sigs=st.lists(st.sampled_from([signal.SIGINT, signal.SIGTERM]), min_size=1, max_size=3))
def test_a_signal_at_any_moment_gives_the_promised_line_and_code(after_output: bool, delay: float,
                                                                  gaps: list[float], sigs: list[int]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp, "out")
        child = _child(["generate", str(SEA), "-o", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       env=_env(PYTHONUNBUFFERED="1"))
        _handlers_installed(child.pid)
        if after_output:  # the moment the work is done: the first path is printed, the rest is the exit
            child.stdout.readline()
            delay = min(delay, 0.05)
        time.sleep(delay)
        for sig, gap in zip(sigs, [0.0, *gaps]):
            time.sleep(gap)
            child.send_signal(sig)
        stdout, stderr = child.communicate(timeout=300)
        left = sorted(os.listdir(out)) if out.is_dir() else []
    err = stderr.decode()
    _no_traceback(err)
    assert child.returncode in {0} | {128 + s for s in sigs}, (child.returncode, err)
    if child.returncode == 0:
        assert err == "" and set(left) == SEA_FILES
    else:
        name = _SIGNAL_NAMES[child.returncode - 128]
        lines = err.splitlines()  # the file is named once the command line is parsed
        assert len(lines) == 1 and lines[0] in (f"{SEA}: interrupted ({name})", f"ftcgen: interrupted ({name})"), err
        assert set(left) in (set(), SEA_FILES), left  # all or nothing, no temporary file


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(delay=st.floats(0.0, 6.0), gap=st.floats(0.0, 0.3), sigs=st.lists(st.sampled_from([signal.SIGINT, signal.SIGTERM]),
                                                                            min_size=1, max_size=3))
def test_signals_in_a_sweep_keep_what_finished_or_nothing(delay: float, gap: float, sigs: list[int]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        model, csv = Path(tmp, "di.yaml"), Path(tmp, "r.csv")
        model.write_text(DEGREES, encoding="utf-8")
        child = _child(["sweep", str(model), "--grid", "controller.tau=-0.1,-0.05,0", "--grid", "controller.ell=100,200",
                        "--out", str(csv)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=_env())
        _handlers_installed(child.pid)
        time.sleep(delay)
        for sig in sigs:
            child.send_signal(sig)
            time.sleep(gap)
        stdout, stderr = child.communicate(timeout=300)
        left = sorted(os.listdir(tmp))
        rows = csv.read_text().splitlines() if csv.exists() else []
    out, err = stdout.decode(), stderr.decode()
    _no_traceback(err)
    # 1: finished before the signal, and some point's verdict is not ok (that is the sweep's result, not the signal's)
    assert child.returncode in {0, 1} | {128 + s for s in sigs}, (child.returncode, err)
    assert set(left) <= {"di.yaml", "r.csv"}, left  # no temporary file
    if child.returncode in (0, 1):
        assert len(rows) == 7 and "PARTIAL" not in out, (rows, out)
        return
    name = _SIGNAL_NAMES[child.returncode - 128]
    if f"PARTIAL: interrupted by {name}" in out:  # stopped between chunks: what finished is written
        assert rows and rows[0].startswith("controller.tau,controller.ell,status"), rows
        assert err.splitlines()[-1] == f"{model}: interrupted ({name})", err
    else:  # interrupted outside the runs: the line, and no CSV
        assert err.splitlines()[-1] in (f"{model}: interrupted ({name})", f"ftcgen: interrupted ({name})"), err
        assert rows == [], rows


def test_a_montecarlo_stopped_by_two_signals_says_so_once() -> None:
    """SIGINT, then SIGTERM while the finished runs are written: exit 130 with the one line (there was none)."""
    with tempfile.TemporaryDirectory() as tmp:
        model, csv = Path(tmp, "di.yaml"), Path(tmp, "r.csv")
        model.write_text(DEGREES, encoding="utf-8")
        child = _child(["montecarlo", str(model), "--samples", "200000", "--workers", "1",
                        "--vary", "controller.tau=uniform(-0.1, 0)", "--out", str(csv)],
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=_env())
        _handlers_installed(child.pid)
        time.sleep(8.0)
        child.send_signal(signal.SIGINT)
        time.sleep(0.3)
        child.send_signal(signal.SIGTERM)
        stdout, stderr = child.communicate(timeout=300)
    err = stderr.decode()
    _no_traceback(err)
    # 130 with SIGINT's line; 143 with SIGTERM's when the SIGINT fell in the Dask cluster's start-up, which
    # swallows it (a known gap, in the stop's note). Either way the code and the one line agree.
    assert child.returncode in (130, 143), (child.returncode, err)
    name = {130: "SIGINT", 143: "SIGTERM"}[child.returncode]
    assert err.splitlines()[-1] == f"{model}: interrupted ({name})", err


@pytest.mark.parametrize("backend", ["nope", "TkAgg", "qtagg"])
def test_the_users_matplotlib_backend_does_not_matter_to_the_command_line(backend: str, tmp_path: Path) -> None:
    """MPLBACKEND=nope made matplotlib's import raise ValueError (exit 3); the command line only writes files."""
    model = tmp_path / "di.yaml"
    model.write_text(DEGREES, encoding="utf-8")
    env = _env(MPLBACKEND=backend, DISPLAY=None, WAYLAND_DISPLAY=None)
    done = subprocess.run([sys.executable, "-m", "ftcgen", "simulate", str(model), "--plot", str(tmp_path / "p.png")],
                          capture_output=True, text=True, timeout=300, env=env)
    _no_traceback(done.stderr)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "p.png").read_bytes().startswith(b"\x89PNG")
