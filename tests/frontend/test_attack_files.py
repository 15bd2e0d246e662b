"""Output files under attack: a failed run leaves every directory exactly as it was.

CI runs as root, and root ignores permission bits, so failures are caused by what
root cannot override: a directory, FIFO, device or symlink where a file should go,
a regular file where a directory should be, an injected OSError in the middle of a
transaction, and SIGINT/SIGTERM delivered while the files are being written.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from ftcgen.util import writer
from hostile import ROOT, SEA, SEA_TEXT, assert_one_line, model_file, replace_once, run, snapshot

SEA_FILES = {"sea.h", "sea.c", "sea.cmake", "sea.mk"}


@pytest.fixture
def existing(tmp_path: Path) -> Path:
    """An output directory with the float build of sea in it and an unrelated file."""
    out = tmp_path / "out"
    assert run(["generate", str(SEA), "-o", str(out), "--set", "controller.scalar=float"]).rc == 0
    (out / "notes.txt").write_text("mine\n")
    return out


# ------------------------------------------------------------------ targets that are not regular files


@pytest.mark.parametrize("kind", ["directory", "fifo", "symlink", "dangling-symlink"])
def test_only_a_regular_file_is_replaced(kind: str, existing: Path, tmp_path: Path) -> None:
    target = existing / "sea.c"
    target.unlink()
    outside = tmp_path / "outside.c"
    outside.write_text("not yours\n")
    if kind == "directory":
        target.mkdir()
    elif kind == "fifo":
        os.mkfifo(target)
    elif kind == "symlink":
        target.symlink_to(outside)
    else:
        target.symlink_to(tmp_path / "nowhere.c")
    before = snapshot(existing)
    line = assert_one_line(run(["generate", str(SEA), "-o", str(existing)]), SEA, 2, ": -o: ")
    assert "only a regular file is ever replaced" in line
    assert snapshot(existing) == before and outside.read_text() == "not yours\n"


@pytest.mark.parametrize("flag", ["--json", "--plot"])
@pytest.mark.parametrize("kind", ["directory", "devnull", "fifo", "missing-dir", "under-a-file", "symlink"])
def test_simulate_targets_are_checked_before_the_run(flag: str, kind: str, tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    target = {"directory": tmp_path, "devnull": Path("/dev/null"), "fifo": tmp_path / "f.json",
              "missing-dir": tmp_path / "no" / "r.json", "under-a-file": tmp_path / "file" / "r.json",
              "symlink": tmp_path / "link.json"}[kind]
    if kind == "fifo":
        os.mkfifo(target)
    if kind == "under-a-file":
        (tmp_path / "file").write_text("x")
    if kind == "symlink":
        target.symlink_to(tmp_path / "real.json")

    def no_run(*args: object) -> None:
        raise AssertionError("the long work started before the target was checked")

    monkeypatch.setattr("ftcgen.sim.simulate.simulate_run", no_run)  # what `simulate` runs
    before = snapshot(tmp_path)
    assert_one_line(run(["simulate", str(SEA), flag, str(target)]), SEA, 2, f": {flag}: ")
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("flag", ["--out", "--plot"])
@pytest.mark.parametrize("kind", ["directory", "devnull", "missing-dir"])
def test_sweep_targets_are_checked_before_the_runs(flag: str, kind: str, tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    target = {"directory": tmp_path, "devnull": Path("/dev/null"), "missing-dir": tmp_path / "no" / "r.csv"}[kind]
    monkeypatch.setattr("ftcgen.sim.sweep_run.sweep", lambda *a, **k: pytest.fail("sweep ran"))
    argv = ["sweep", str(SEA), "--grid", "controller.tau=-0.1,0", "--grid", "controller.ell=100,200", flag, str(target)]
    assert_one_line(run(argv), SEA, 2, f": {flag}: ")


@pytest.mark.parametrize("where", ["file", "file-parent", "dev"])
def test_output_directory_that_cannot_be(where: str, tmp_path: Path) -> None:
    (tmp_path / "plain").write_text("x")
    out = {"file": tmp_path / "plain", "file-parent": tmp_path / "plain" / "sub", "dev": Path("/dev/null/sub")}[where]
    before = snapshot(tmp_path)
    assert_one_line(run(["generate", str(SEA), "-o", str(out)]), SEA, 2, ": -o: ")
    assert snapshot(tmp_path) == before


# ------------------------------------------------------------------ failures in the middle


def _fail_on_call(monkeypatch: pytest.MonkeyPatch, name: str, when: int, exc: BaseException) -> None:
    real = getattr(writer.os, name)
    calls = {"n": 0}

    def flaky(*args: object, **kwargs: object) -> object:
        calls["n"] += 1
        if calls["n"] == when:
            raise exc
        return real(*args, **kwargs)

    monkeypatch.setattr(writer.os, name, flaky)


@pytest.mark.parametrize("name, when", [("replace", 1), ("replace", 2), ("replace", 4), ("write", 1), ("write", 3),
                                        ("link", 2), ("fsync", 4)])
def test_a_failure_anywhere_restores_every_file(name: str, when: int, existing: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    before = snapshot(existing)
    _fail_on_call(monkeypatch, name, when, OSError(28, "No space left on device"))
    line = assert_one_line(run(["generate", str(SEA), "-o", str(existing)]), SEA, 2, ": -o: cannot write")
    assert "nothing was changed" in line
    assert snapshot(existing) == before


@pytest.mark.parametrize("when", [1, 3])
def test_a_failed_run_creates_no_directory(when: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "a" / "b" / "c"
    _fail_on_call(monkeypatch, "write", when, OSError(5, "Input/output error"))
    assert_one_line(run(["generate", str(SEA), "-o", str(out)]), SEA, 2)
    assert snapshot(tmp_path) == {}


def test_bad_input_creates_no_directory(tmp_path: Path) -> None:
    bad = model_file(tmp_path, replace_once(SEA_TEXT, "tau: -0.1", "tau: -0.3"))
    out = tmp_path / "new" / "dir"
    assert_one_line(run(["generate", str(bad), "-o", str(out)]), bad, 2)
    assert not (tmp_path / "new").exists()


def test_an_interrupt_is_a_failure_too(existing: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    before = snapshot(existing)
    _fail_on_call(monkeypatch, "replace", 2, KeyboardInterrupt())
    outcome = run(["generate", str(SEA), "-o", str(existing)])
    assert outcome.rc == 130 and outcome.err.count("\n") == 1 and "interrupted" in outcome.err
    assert snapshot(existing) == before


# ------------------------------------------------------------------ modes and leftovers


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_outputs_honour_the_umask(umask: int, mode: int, tmp_path: Path) -> None:
    old = os.umask(umask)
    try:
        assert run(["generate", str(SEA), "-o", str(tmp_path / "out")]).rc == 0
    finally:
        os.umask(old)
    entries = snapshot(tmp_path / "out")
    assert set(entries) == SEA_FILES  # no temporary or backup file is left
    assert {m for _, m, _ in entries.values()} == {mode}


def test_replacing_keeps_unrelated_files_and_leaves_no_temporaries(existing: Path) -> None:
    assert run(["generate", str(SEA), "-o", str(existing)]).rc == 0
    assert set(snapshot(existing)) == SEA_FILES | {"notes.txt"}
    assert "typedef double sea_real;" in (existing / "sea.h").read_text()


# ------------------------------------------------------------------ signals, in a child process

_SIGNAL_CHILD = """
import os, signal, sys
from ftcgen.util import writer
from ftcgen.cli import main
real = writer._Transaction.{method}
count = {{"n": 0}}
def patched(self, *args):
    count["n"] += 1
    if count["n"] == {when}:
        os.kill(os.getpid(), signal.{sig})
    return real(self, *args)
writer._Transaction.{method} = patched
sys.exit(main(["generate", {sea!r}, "-o", {out!r}]))
"""


@pytest.mark.parametrize("sig, method, when", [("SIGTERM", "stage", 2), ("SIGTERM", "swap_all", 1),
                                               ("SIGINT", "stage", 3), ("SIGINT", "stage", 1)])
def test_signals_while_writing_leave_the_directory_as_it_was(sig: str, method: str, when: int, existing: Path) -> None:
    before = snapshot(existing)
    code = _SIGNAL_CHILD.format(method=method, when=when, sig=sig, sea=str(SEA), out=str(existing))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 128 + getattr(signal, sig), done.stderr
    assert done.stderr.count("\n") == 1 and "interrupted" in done.stderr, done.stderr
    assert snapshot(existing) == before


def test_signal_into_a_new_directory_removes_it(tmp_path: Path) -> None:
    out = tmp_path / "fresh" / "out"
    code = _SIGNAL_CHILD.format(method="stage", when=3, sig="SIGTERM", sea=str(SEA), out=str(out))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 128 + signal.SIGTERM, done.stderr
    assert not (tmp_path / "fresh").exists()
