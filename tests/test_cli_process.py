"""The command line as a process: plot formats, the environment, stdout that fails, signals.

Each class is driven by hypothesis over what varies (the format, the environment, the
command, the moment a signal arrives), bounded in examples, against a real child
process where the behaviour is the process's (exit code, stderr, what is left on disk).
The exit codes and their lines are the ones docs/cli.md promises.
"""

from __future__ import annotations

import ast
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


_SIGNAL_NAMES = {signal.SIGINT: "SIGINT", signal.SIGTERM: "SIGTERM", signal.SIGHUP: "SIGHUP"}
_HANDLED = sorted(_SIGNAL_NAMES)


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(after_output=st.booleans(), delay=st.floats(0.0, 4.0), gaps=st.lists(st.floats(0.0, 0.15), max_size=2),
       sigs=st.lists(st.sampled_from(_HANDLED), min_size=1, max_size=3))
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
@given(delay=st.floats(0.0, 6.0), gap=st.floats(0.0, 0.3), sigs=st.lists(st.sampled_from(_HANDLED),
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


def _frames_of_ftcgen(err: str) -> list[str]:
    """Files of ftcgen in a traceback, but for the package's own ``__init__`` (and its version), which
    ``python -m`` imports before any entry point can run."""
    files = re.findall(r'File "([^"]+)"', err)
    return [f for f in files if "/ftcgen/" in f and Path(f).name not in ("__init__.py", "version.py")]


@pytest.mark.parametrize("start", ["spawn", "entry"])
@pytest.mark.parametrize("delay", [0.0, 0.01, 0.03, 0.1])
@pytest.mark.parametrize("sig", _HANDLED)
def test_a_signal_at_start_up_is_the_line_or_the_interpreters_default_never_ftcgens_traceback(
        start: str, delay: float, sig: int) -> None:
    """``delay`` s after the spawn, or after ftcgen.entry installed its handlers (the first thing it does).

    From the entry point on, a signal is exit 128 + its number with one line (it used to be
    a traceback or a silent death during the tenth of a second of importing the command line).
    Before it, in the interpreter's own start-up (site, runpy), Python's default action is
    all there can be: killed by the signal, or for SIGINT Python's KeyboardInterrupt, never
    in a module of ftcgen (docs/cli.md, "Signals").
    """
    child = _child(["check", str(SEA)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=_env())
    if start == "entry":
        _handlers_installed(child.pid)
    time.sleep(delay)
    child.send_signal(sig)
    _, stderr = child.communicate(timeout=300)
    err, name = stderr.decode(), _SIGNAL_NAMES[sig]
    assert not _frames_of_ftcgen(err), err
    if child.returncode == 128 + sig:
        assert err.splitlines() in ([f"ftcgen: interrupted ({name})"], [f"{SEA}: interrupted ({name})"]), err
        return
    assert start == "spawn", (child.returncode, err)  # ftcgen's handlers were in place: it must have said so
    if sig != signal.SIGINT:
        assert child.returncode == -sig and err == "", (child.returncode, err)
    elif "Exception ignored in" in err:  # Python dropped a KeyboardInterrupt raised in an import callback
        assert child.returncode in (0, 1) and "KeyboardInterrupt" in err, (child.returncode, err)  # the run went on
    else:  # Python's KeyboardInterrupt during site or runpy (exit 1 when site's import fails), or killed
        assert child.returncode in (-sig, 1) and (err == "" or err.rstrip().endswith("KeyboardInterrupt")), err


_TRIP_CHILD = """
import ctypes, importlib.abc, os, sys

class Trip(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name == os.environ["TRIP_MODULE"]:
            sys.meta_path.remove(self)
            ctypes.pythonapi.PyCapsule_Import.restype = ctypes.c_void_p
            ctypes.pythonapi.PyCapsule_Import(b"_ftcgen_trip.capsule", 0)
        return None

sys.meta_path.insert(0, Trip())
sys.path.insert(0, os.environ["TRIP_DIR"])
from ftcgen.entry import main
sys.argv = ["ftcgen", *sys.argv[1:]]
sys.exit(main())
"""


@pytest.mark.parametrize("module", ["argparse", "numpy"])
@pytest.mark.parametrize("sig", _HANDLED)
def test_a_signal_that_c_code_turns_into_an_import_error_is_still_the_interruption(
        module: str, sig: int, tmp_path: Path) -> None:
    """The signal lands while C code imports a module (NumPy's extensions do, through CPython's
    ``PyCapsule_Import``), which replaces the KeyboardInterrupt by an ImportError. Here that is made
    to happen on purpose: the real ``PyCapsule_Import`` imports a module that signals its own process,
    just before ``argparse`` (imported with the command line, the entry point's handlers in place) or
    ``numpy`` (imported by the command, under the command line's handlers). It used to be exit 3,
    "internal error (ImportError ...)", in a CI run where a SIGTERM hit NumPy's import.
    """
    (tmp_path / "_ftcgen_trip.py").write_text("import os\nos.kill(os.getpid(), int(os.environ['TRIP_SIGNAL']))\n")
    done = subprocess.run([sys.executable, "-c", _TRIP_CHILD, "check", str(SEA)], capture_output=True, text=True,
                          timeout=300, env=_env(TRIP_MODULE=module, TRIP_SIGNAL=str(sig), TRIP_DIR=str(tmp_path)))
    name = _SIGNAL_NAMES[sig]
    assert done.returncode == 128 + sig, (done.returncode, done.stderr)
    assert done.stderr.splitlines() in ([f"ftcgen: interrupted ({name})"], [f"{SEA}: interrupted ({name})"]), done.stderr


def test_the_entry_point_imports_nothing_before_its_handlers() -> None:
    """The handlers come before anything slow: importing ftcgen.entry loads the package, its version and itself.
    The console script and ``python -m ftcgen`` both start there."""
    assert 'ftcgen = "ftcgen.entry:main"' in (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    assert "from ftcgen.entry import main" in (ROOT / "ftcgen" / "__main__.py").read_text(encoding="utf-8")
    code = "import sys; before = set(sys.modules); import ftcgen.entry; print(sorted(set(sys.modules) - before))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=_env())
    assert done.returncode == 0, done.stderr
    assert set(ast.literal_eval(done.stdout)) <= {"__future__", "ftcgen", "ftcgen.version", "ftcgen.entry", "_signal"}, done.stdout


def test_a_montecarlo_stopped_by_two_signals_says_so_once() -> None:
    """SIGINT, then SIGTERM 0.3 s later: the first decides, wherever it lands (exit 130, SIGINT's one line)."""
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
    assert child.returncode == 130, (child.returncode, err)
    assert _said(err) == [f"{model}: interrupted (SIGINT)"], err


def _said(err: str) -> list[str]:
    """The lines of stderr without the progress bar's frames (tqdm redraws its line with carriage returns)."""
    lines = [part.split("\r")[-1] for part in err.split("\n")]
    return [line for line in lines if line.strip() and not re.match(r"\s*runs:\s+\d+%\|", line)]


def _children(pid: int) -> list[int]:
    found = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            found += [int(k) for k in (task / "children").read_text().split()]
        except OSError:  # the thread has ended
            pass
    return found


def _cluster_starting(child: subprocess.Popen[bytes], timeout: float = 240.0) -> None:
    """Wait until ``child`` begins to start its Dask LocalCluster.

    Its first child process is multiprocessing's resource tracker, which ftcgen starts as
    the first step of the cluster's start-up (the worker processes follow).
    """
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        assert child.poll() is None, "exited before starting the cluster"
        for pid in _children(child.pid):
            try:
                if b"resource_tracker" in Path(f"/proc/{pid}/cmdline").read_bytes():
                    return
            except OSError:
                pass
        time.sleep(0.01)
    raise AssertionError("the Dask cluster never started")


# 4000 runs of 2 s: the runs outlast the latest signal (3.3 s in), on an idle machine too
MC_ARGV = ["--samples", "4000", "--workers", "1", "--vary", "controller.tau=uniform(-0.1, 0)",
           "--set", "simulation.duration=2"]


@pytest.mark.parametrize("command, delay, group", [("montecarlo", 0.0, False), ("montecarlo", 0.4, False),
                                                   ("montecarlo", 1.5, False), ("montecarlo", 3.0, False),
                                                   ("sweep", 0.2, False), ("montecarlo", 0.4, True),
                                                   ("montecarlo", 1.5, True)])
def test_a_signal_during_the_dask_clusters_start_up_decides_the_outcome(command: str, delay: float,
                                                                         group: bool) -> None:
    """SIGINT at ``delay`` s into the LocalCluster's start-up (worker spawn, connect, compile, the runs),
    SIGTERM 0.3 s later: exit 130 with SIGINT's line alone. It used to be ignored while the
    cluster started (so that the workers inherited the ignore), and SIGTERM decided.
    ``group``: the SIGINT goes to the whole process group, as a terminal's Ctrl-C does: the
    worker processes, started meanwhile, must not answer it with tracebacks of their own."""
    with tempfile.TemporaryDirectory() as tmp:
        model, csv = Path(tmp, "di.yaml"), Path(tmp, "r.csv")
        model.write_text(DEGREES, encoding="utf-8")
        argv = [*MC_ARGV, "--out", str(csv)] if command == "montecarlo" else \
            ["--grid", "controller.tau=-0.1:0:0.001", "--scheduler", "local", "--jobs", "1", "--out", str(csv)]
        child = _child([command, str(model), *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=_env(),
                       start_new_session=group)
        _cluster_starting(child)
        time.sleep(delay)
        if group:
            os.killpg(child.pid, signal.SIGINT)
        else:
            child.send_signal(signal.SIGINT)
        time.sleep(0.3)
        child.send_signal(signal.SIGTERM)
        stdout, stderr = child.communicate(timeout=120)
        left = set(os.listdir(tmp))
        rows = csv.read_text().splitlines() if csv.exists() else []
    err = stderr.decode()
    _no_traceback(err)
    assert child.returncode == 130, (delay, child.returncode, err)
    assert _said(err) == [f"{model}: interrupted (SIGINT)"], err
    assert left <= {"di.yaml", "r.csv"}, left  # no temporary file
    assert len({row.count(",") for row in rows}) <= 1, rows  # the CSV, if any, is whole: the runs that finished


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
