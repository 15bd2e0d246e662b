"""Command line: ``ftcgen FILE`` (= ``ftcgen generate FILE``), ``check``, ``simulate``, ``sweep``, ``montecarlo``.

Exit codes: 0 success, 1 a design check failed or a run diverged, 2 bad input, a missing
tool or an exhausted budget (one line on stderr: ``<file>: <key path>: <problem>``; one
such line per missing or unknown key, all of a file's at once),
3 an internal defect (one line too), 128 + signal number when interrupted (130, 143), 141 quietly
when stdout is a pipe whose reader has gone. docs/cli.md has the table, the environment
(compiler, TMPDIR, encodings), failed stdout writes and when a signal is acted on.
"""

from __future__ import annotations

import argparse
import errno
import os
import signal
import sys
import warnings
from pathlib import Path
from dataclasses import dataclass
from typing import Any, NoReturn, Sequence, TextIO, cast

from ftcgen.codegen.writer import Interrupted, check_directory, check_target, disarm_signals, signals_raise
from ftcgen.firmware.clock import DEFAULT_CLOCK_MHZ, checked_clock
from ftcgen.errors import MAX_SOURCE_CHARS, CheckFailed, InputError, clean, reset_limits, resource_error, set_limit

EXIT_OK, EXIT_CHECK_FAILED, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3
PRINTED_PATH_CHARS = 4096
LIMIT_HELP = "raise a budget, e.g. derive_ops=10000000 (docs/cli.md, \"Limits\"; also FTCGEN_MAX_<NAME>)"
COMMANDS = ("generate", "check", "simulate", "report", "sweep", "montecarlo", "design", "init", "schema")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise InputError("usage", message)


def _unknown_options(parser: argparse.ArgumentParser, argv: Sequence[str]) -> list[str]:
    """The options of ``argv`` that neither ftcgen nor its subcommand knows (nor abbreviate).

    argparse reports a missing required argument before an unknown option, so ``ftcgen --nope``
    said "the following arguments are required: command"; the option typed is the better news.
    """
    subs = next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)
    command = next((a for a in argv if not a.startswith("-")), None)
    parsers = [parser] + ([subs.choices[command]] if subs is not None and command in subs.choices else [])
    known = [o for p in parsers for a in p._actions for o in a.option_strings]
    unknown = []
    for arg in argv:
        if arg == "--":
            break
        name = arg.split("=", 1)[0]
        if name.startswith("-") and name not in ("-", "") and not _is_number(name) and \
                not any(o.startswith(name) for o in known if name.startswith("--")) and name not in known:
            unknown.append(name)
    return unknown


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def build_parser() -> argparse.ArgumentParser:
    from ftcgen.version import __version__

    parser = _Parser(prog="ftcgen", description="Generate and verify finite-time tracking controllers in C99.")
    parser.add_argument("--version", action="version", version=f"ftcgen {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    gen = sub.add_parser("generate", help="write <name>.h and <name>.c")
    gen.add_argument("file", type=Path)
    gen.add_argument("-o", "--output", type=Path, default=Path("generated"), help="output directory (default: generated)")
    gen.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE", help="override a YAML value")
    chk = sub.add_parser("check", help="validate and analyse the design (exit 1 if a check fails)")
    chk.add_argument("file", type=Path)
    chk.add_argument("--json", action="store_true", help="print the analysis as JSON")
    chk.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE")
    sim = sub.add_parser("simulate", help="closed loop with the true plant of the simulation: section")
    sim.add_argument("file", type=Path)
    sim.add_argument("--json", type=Path, metavar="OUT", help="write config, metrics and signals")
    sim.add_argument("--plot", type=Path, metavar="OUT.png", help="output and reference, error, u with its limits")
    sim.add_argument("--plot-states", action="store_true",
                     help="with --plot: a panel per further state x2..xn against its generator x*_i")
    sim.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE")
    rep = sub.add_parser("report", help="Cortex-M4F flash, RAM, stack and instructions per step")
    rep.add_argument("file", type=Path)
    rep.add_argument("--html", type=Path, metavar="OUT.html",
                     help="one self-contained page: model, generators, design check, simulation, firmware, C API")
    rep.add_argument("--clock-mhz", type=float, default=None, metavar="MHZ",
                     help=f"core clock for the time per step and its share of the tick (default {DEFAULT_CLOCK_MHZ:g})")
    ini = sub.add_parser("init", help="write a commented model file to fill in (every key, its default and values)")
    ini.add_argument("name", metavar="NAME", help="model name: lowercase C identifier, the prefix of the C")
    ini.add_argument("--states", required=True, metavar="a,b,c", help="state names x1..xn, comma-separated")
    ini.add_argument("--input", required=True, metavar="u", help="name of the control input")
    ini.add_argument("-o", "--output", type=Path, metavar="FILE", help="where to write it (default: NAME.yaml)")
    ini.add_argument("--force", action="store_true", help="replace FILE if it exists")
    ini.add_argument("--schema", metavar="PATH|URL", help="$schema of the first line (default: the shipped schema file)")
    sch = sub.add_parser("schema", help="print the JSON Schema of the model file")
    sch.add_argument("--path", action="store_true", help="print where the shipped schema file is instead")
    swp = sub.add_parser("sweep", help="closed-loop runs in C over a grid of gains and plant mismatch")
    swp.add_argument("file", type=Path)
    swp.add_argument("--grid", action="append", default=[], required=True, metavar="KEY=VALUES",
                     help="start:stop:step or a comma list; keys controller.K, K[i], poles, tau, ell, u_limits, "
                          "u_limits[i], simulation.parameters.<name>")
    swp.add_argument("--jobs", type=int, default=1, metavar="N", help="worker processes (default 1)")
    swp.add_argument("--out", type=Path, metavar="results.csv", help="write the CSV here (default: stdout)")
    swp.add_argument("--plot", type=Path, metavar="heatmap.png", help="heatmap of --metric over a 2-D grid")
    swp.add_argument("--metric", default="ise", help="metric of the heatmap and the summary (default ise)")
    swp.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE")
    swp.add_argument("--scheduler", metavar="local|tcp://HOST:PORT",
                     help="run on Dask: local = a LocalCluster of --jobs workers, or a running `dask scheduler`")
    from ftcgen.sim.montecarlo_cli import add_montecarlo_parser

    add_montecarlo_parser(sub)
    dsg = sub.add_parser("design", help="gains from closed-loop poles or a pole pattern; prints the controller: block",
                         description="Compute K so that the tau = 0 law, linearised where `check` linearises, has the "
                                     "given closed-loop poles (docs/design-and-checks.md, pole placement). -o writes the whole model file with the "
                                     "new K (YAML comments of the input are not kept).")
    dsg.add_argument("file", type=Path)
    dsg.add_argument("--closed-loop-poles", metavar="LIST", help="YAML list, e.g. '[-20, [-15, 5], [-15, -5]]' (rad/s)")
    dsg.add_argument("--pattern", choices=("repeated", "butterworth", "bessel"), help="pole pattern of --bandwidth")
    dsg.add_argument("--bandwidth", metavar="W|max", help="pattern bandwidth in rad/s, or max: the fastest the rate allows")
    dsg.add_argument("--max-radius", type=float, default=0.9, metavar="R",
                     help="largest ZOH spectral radius for --bandwidth max (default 0.9)")
    dsg.add_argument("-o", "--output", type=Path, metavar="NEW.yaml", help="write the model file with the new K")
    dsg.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE")
    for command in sub.choices.values():
        command.add_argument("--limit", action="append", default=[], metavar="NAME=N", help=LIMIT_HELP)
    return parser


def _design(args: argparse.Namespace) -> int:
    from ftcgen.design.synthesis import design_command
    from ftcgen.loopcheck import run_judgement

    _require_compiler("design")  # every candidate is judged by its closed-loop run of the C
    print(design_command(args.file, args.set, args.closed_loop_poles, args.pattern, args.bandwidth,
                         args.max_radius, args.output, judge=run_judgement))
    return EXIT_OK


def _generate(args: argparse.Namespace) -> int:
    from ftcgen.pipeline import generate_file
    from ftcgen.codegen.writer import write_files

    check_directory(args.output, "-o")
    notes: list[str] = []
    files = generate_file(args.file, args.set, notes)
    for path in write_files(args.output, files):
        print(clean(str(path), PRINTED_PATH_CHARS))  # a path with control characters is shown escaped
    for note in notes:  # after the writes: a failed write is then its one line alone
        _say(f"ftcgen: {clean(str(args.file), MAX_SOURCE_CHARS)}: {note}")
    return EXIT_OK


def _check(args: argparse.Namespace) -> int:
    from ftcgen.loopcheck import checked
    from ftcgen.model import ReferenceKind
    from ftcgen.pipeline import load_model
    from ftcgen.sim.simulate import json_text

    model = load_model(args.file, args.set)
    if model.reference.kind is not ReferenceKind.EXTERNAL:
        _require_compiler("check")  # "passed" needs the closed-loop run of the C
    report = checked(model)
    print(json_text(report.as_dict(), indent=2) if args.json else report.text())
    return EXIT_OK if report.ok else EXIT_CHECK_FAILED


def _require_compiler(command: str) -> None:
    """The bench compiles C: a blank, missing or failing compiler (or TMPDIR) is one line, before any work."""
    from ftcgen.sim.compiler import compiler_problem

    problem = compiler_problem()
    if problem is not None:
        raise InputError(command, problem)


def _simulate(args: argparse.Namespace) -> int:
    import tempfile

    from ftcgen.codegen.writer import commit_files
    from ftcgen.model import Law
    from ftcgen.pipeline import load_model
    from ftcgen.sim.metric_table import metric_table
    from ftcgen.sim.simulate import json_text, result_json, run_judgement, simulate_run, verdict_failure
    from ftcgen.sim.stiffness import tell

    for flag, target in (("--json", args.json), ("--plot", args.plot)):
        if target is not None:
            check_target(target, flag)
    if args.plot_states and args.plot is None:
        raise InputError("--plot-states", "draws panels of --plot: give --plot OUT.png too")
    if args.plot is not None:
        from ftcgen.sim.plots import check_plot_target

        check_plot_target(args.plot)  # a missing matplotlib or an unknown format: bad input before, not after, the run
    model = load_model(args.file, args.set)
    if model.baseline.law is Law.FTC:
        _require_compiler("simulate")
    trace, line = simulate_run(model, progress=True)
    judgement = run_judgement(model, trace)
    data = result_json(model, trace, args.set)
    outputs: dict[Path, str | bytes] = {}
    if args.json:
        outputs[args.json] = json_text(data)
    if args.plot:
        from ftcgen.sim.plots import law_label, plot_runs

        with tempfile.TemporaryDirectory(prefix="ftcgen-plot-") as tmp:
            staged = Path(tmp) / args.plot.name  # the same suffix: matplotlib picks the format from it
            plot_runs([(law_label(model), trace)], staged, title=model.name, model=model, states=args.plot_states)
            outputs[args.plot] = staged.read_bytes()
    commit_files(outputs, "--json" if args.json else "--plot")
    print(judgement.line())  # first: the metrics below mean little for a run that is not ok
    print(metric_table(model, data["metrics"]))
    if not judgement.ok:
        raise verdict_failure("simulate", judgement, line)  # exit 1, one line on stderr
    tell(line, str(args.file))
    return EXIT_OK


def _report(args: argparse.Namespace) -> int:
    from ftcgen.firmware.toolchain import FirmwareError
    from ftcgen.pipeline import load_model
    from ftcgen.firmware.report import report_text

    if args.html is not None:
        from ftcgen.htmlreport import html_report_command

        check_target(args.html, "--html")  # a bad target or clock before the file is read
        checked_clock(args.clock_mhz)
        lines, banner = html_report_command(load_model(args.file), args.file, args.html, clock_mhz=args.clock_mhz)
        print(lines)
        if not banner["ok"]:  # the page is written, its first line in red; exit 1 with one line
            raise CheckFailed("report", banner["text"])
        return EXIT_OK
    clock = checked_clock(args.clock_mhz)
    model = load_model(args.file)  # bad input is reported as such before any tool runs
    try:
        text = report_text(model, str(args.file), clock)
    except FirmwareError as exc:
        raise InputError("report", str(exc).splitlines()[0]) from None
    return _print_with_verdict(model, text, str(args.file))


def _print_with_verdict(model: Any, text: str, source: str) -> int:
    """The text report after the closed-loop verdict of the file's run (none for an external reference)."""
    from ftcgen.model import ReferenceKind
    from ftcgen.sim.simulate import run_judgement, simulate_run, verdict_failure
    from ftcgen.sim.stiffness import tell

    if model.reference.kind is ReferenceKind.EXTERNAL:
        print("closed-loop verdict: no run (the reference is external)")
        print(text)
        return EXIT_OK
    trace, line = simulate_run(model)
    judgement = run_judgement(model, trace)
    print(f"closed-loop {judgement.line()}")
    print(text)
    if not judgement.ok:
        raise verdict_failure("report", judgement, line)
    tell(line, source)
    return EXIT_OK


def _sweep(args: argparse.Namespace) -> int:
    from ftcgen.sim.sweep_output import sweep_main

    _require_compiler("sweep")
    return sweep_main(args.file, args.grid, args.set, args.jobs, args.out, args.plot, args.metric, args.scheduler)


def _montecarlo(args: argparse.Namespace) -> int:
    from ftcgen.sim.montecarlo_report import montecarlo_main

    _require_compiler("montecarlo")
    return montecarlo_main(args)


def _init(args: argparse.Namespace) -> int:
    from ftcgen.codegen.writer import check_target, commit_files
    from ftcgen.frontend.scaffold import init_text, next_steps

    target = args.output if args.output is not None else Path(f"{args.name}.yaml")
    text = init_text(args.name, args.states.split(","), args.input, args.schema, target.name)
    check_target(target, "-o")
    if target.exists() and not args.force:
        raise InputError("-o", f"{target} exists; --force replaces it")
    commit_files({target: text}, "-o")
    print(clean(str(target), PRINTED_PATH_CHARS))
    print(next_steps(target, args.name))
    return EXIT_OK


def _schema(args: argparse.Namespace) -> int:
    from ftcgen.frontend.schema import schema_path, schema_text

    if args.path:
        print(schema_path())
    else:
        sys.stdout.write(schema_text())
    return EXIT_OK


HANDLERS = {"generate": _generate, "check": _check, "simulate": _simulate, "report": _report, "sweep": _sweep,
            "montecarlo": _montecarlo, "design": _design,
            "init": _init, "schema": _schema}


class OutputFailed(Exception):
    """A write to standard output failed (a full device, a closed pipe): told apart from the files' errors."""

    def __init__(self, exc: OSError) -> None:
        super().__init__(exc.errno, exc.strerror)
        self.errno, self.strerror = exc.errno, exc.strerror or str(exc)


class _Stdout:
    """``sys.stdout`` during a command: its failures raise :class:`OutputFailed`, unencodable text is escaped.

    An ASCII-only stdout (``PYTHONIOENCODING=ascii``, a unit "°") gets ``\\xb0`` as stderr
    does, rather than losing the run; a failed write is the run's error, not silence.
    """

    def __init__(self, stream: TextIO | None) -> None:
        self._stream = stream  # None when the process started with descriptor 1 closed (`>&-`)

    def write(self, text: str) -> int:
        if self._stream is None:
            raise OutputFailed(OSError(errno.EBADF, os.strerror(errno.EBADF)))
        try:
            try:
                return self._stream.write(text)
            except UnicodeEncodeError:  # nothing was written: TextIOWrapper encodes before it buffers
                encoding = getattr(self._stream, "encoding", None) or "ascii"
                return self._stream.write(text.encode(encoding, "backslashreplace").decode(encoding))
        except OSError as exc:
            raise OutputFailed(exc) from None

    def flush(self) -> None:
        if self._stream is None:
            return  # nothing can have been written
        try:
            self._stream.flush()
        except OSError as exc:
            raise OutputFailed(exc) from None

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


@dataclass
class _Run:
    """What the outcome's line needs to know: the file and the command, once parsed."""

    source: str = ""
    command: str = "ftcgen"


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; every outcome is an exit code and, unless 0, exactly one line on stderr.

    Without ``argv`` this is the process itself (the console script, ``python -m ftcgen``):
    from the moment it starts to the exit, SIGINT and SIGTERM give the promised line and
    128 + the signal, or, once the outcome is decided, are ignored (see docs/cli.md).
    """
    process = argv is None
    if process:  # the command line only writes files: a screen backend (or a misspelt one) is not for it
        os.environ["MPLBACKEND"] = "agg"
    args_list = list(sys.argv[1:] if argv is None else argv)
    if args_list and args_list[0] not in COMMANDS and not args_list[0].startswith("-"):
        args_list.insert(0, "generate")
    reset_limits()
    run, stdout = _Run(), cast("TextIO | None", sys.stdout)
    sys.stdout = _Stdout(stdout)  # type: ignore[assignment]
    try:
        return _guarded(args_list, run, stdout, process)
    finally:
        sys.stdout = stdout
        reset_limits()  # a --limit is this command's: an API call after main() in the same process has the defaults


def _guarded(args_list: list[str], run: _Run, stdout: TextIO | None, process: bool) -> int:
    """The command under ``signals_raise``: the one signal it acts on, wherever it lands, is the outcome."""
    try:
        with signals_raise(for_process=process):
            try:
                code, lines = _outcome(args_list, run)
                disarm_signals()  # decided: a signal from here on is ignored, not a traceback
                if not lines and code in _SIGNAL_EXITS:  # sweep, montecarlo: stopped by a signal, what finished written
                    lines = [_interrupted_line(run, code - 128)]
            except KeyboardInterrupt as exc:  # the one signal arrived after the command, before the decision
                code, lines = _interrupted(exc, run)
            for line in lines:
                _say(line)
            _settle(stdout, process)
        return code
    except KeyboardInterrupt as exc:  # in the instant between installing the handlers and the work
        code, lines = _interrupted(exc, run)
        if process:  # the interpreter's exit would put the default handlers back: no line, or a traceback
            for sig in (signal.SIGINT, signal.SIGTERM):
                signal.signal(sig, signal.SIG_IGN)
        for line in lines:
            _say(line)
        return code


def _outcome(args_list: list[str], run: _Run) -> tuple[int, list[str]]:
    """The exit code of the command and its lines for stderr (none for 0)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # library warnings would break the one-line promise
            try:
                parser = build_parser()
                args = parser.parse_args(args_list)
            except InputError as exc:
                unknown = _unknown_options(parser, args_list)
                if "required" in str(exc) and unknown:
                    raise InputError("usage", f"unrecognized arguments: {' '.join(unknown)}") from None
                raise
            except SystemExit as exc:  # --help, --version: printed, then argparse exits
                sys.stdout.flush()
                return (exc.code if isinstance(exc.code, int) else EXIT_OK), []
            run.source, run.command = str(getattr(args, "file", "") or ""), args.command
            for item in getattr(args, "limit", None) or []:
                set_limit(item)
            code = HANDLERS[args.command](args)
            sys.stdout.flush()  # a full device or a closed pipe is this command's failure, not lost at exit
            return code, []
    except OutputFailed as exc:
        if exc.errno == errno.EPIPE:  # the reader is gone (`| head`): quiet, as a GNU tool killed by SIGPIPE
            return 128 + signal.SIGPIPE, []
        return EXIT_BAD_INPUT, [f"ftcgen: standard output: write failed: {exc.strerror}"]
    except CheckFailed as exc:
        return EXIT_CHECK_FAILED, [exc.at(run.source).line()]
    except InputError as exc:  # one line per problem: InputErrors collects every missing and unknown key
        return EXIT_BAD_INPUT, exc.at(run.source).lines() if run.source else [f"ftcgen: {line}" for line in exc.lines()]
    except KeyboardInterrupt as exc:
        return _interrupted(exc, run)
    except Exception as exc:
        mapped = environment_error(exc, run.command)
        if mapped is not None:
            return EXIT_BAD_INPUT, [mapped.at(run.source).line() if run.source else f"ftcgen: {mapped.line()}"]
        return EXIT_INTERNAL, [f"ftcgen: internal error ({type(exc).__name__}: {clean(str(exc), 200)}); please report it"]


_SIGNAL_EXITS = {128 + signal.SIGINT, 128 + signal.SIGTERM}


def _interrupted(exc: KeyboardInterrupt, run: _Run) -> tuple[int, list[str]]:
    # Interrupted, or entry.EarlyInterrupt when a signal lands while these handlers are being installed
    signum = exc.signum if isinstance(exc, Interrupted) else getattr(exc, "signum", signal.SIGINT)
    return 128 + signum, [_interrupted_line(run, signum)]


def _interrupted_line(run: _Run, signum: int) -> str:
    return f"{clean(run.source, MAX_SOURCE_CHARS) or 'ftcgen'}: interrupted ({signal.Signals(signum).name})"


def _settle(stdout: TextIO | None, process: bool) -> None:
    """After a failed stdout, the interpreter's own last flush must not fail again ("Exception ignored")."""
    if not process or stdout is None:
        return
    try:
        stdout.flush()
    except (OSError, ValueError):
        try:
            null = os.open(os.devnull, os.O_WRONLY)
            os.dup2(null, stdout.fileno())
            os.close(null)
        except (OSError, ValueError):
            pass


def environment_error(exc: BaseException, command: str) -> InputError | None:
    """The one line of an exception the input or the machine caused, or None for a defect.

    A missing or failing tool (gcc, valgrind, the arm-none-eabi toolchain, qemu, cppcheck),
    an operating-system error (a missing file, no space, a read-only file system) and an
    exhausted resource (``errors.resource_error``) are not bugs of ftcgen.
    """
    mapped = resource_error(exc, command)
    if mapped is not None:
        return mapped
    try:
        from ftcgen.firmware.toolchain import FirmwareError, ToolMissing
    except ImportError:  # pragma: no cover - the package is whole
        FirmwareError = ToolMissing = ()  # type: ignore[misc,assignment]
    if isinstance(exc, ToolMissing):
        return InputError(command, f"needs {', '.join(exc.packages)}: apt-get install -y {' '.join(exc.packages)}")
    if isinstance(exc, FirmwareError):
        lines = str(exc).splitlines()
        return InputError(command, lines[0] if lines else type(exc).__name__)
    if isinstance(exc, ModuleNotFoundError) and exc.name and not exc.name.startswith("ftcgen"):
        return InputError(command, f"needs the Python package {exc.name.split('.')[0]} (pip install it)")
    if isinstance(exc, OSError):
        name = exc.filename if exc.filename is not None else ""
        if exc.errno == errno.ENOENT and name and os.sep not in str(name).lstrip("./"):
            return InputError(command, f"{name}: not found on PATH (is it installed?)")
        return InputError(command, f"{name}{': ' if name else ''}{exc.strerror or exc}")
    return None


def _say(line: str) -> None:
    """Write one line to stderr, whatever its encoding (the line is already escaped)."""
    if sys.stderr is None:  # started with descriptor 2 closed: print(file=None) would write to stdout
        return
    try:
        print(line, file=sys.stderr)
        sys.stderr.flush()
    except (OSError, ValueError):  # stderr closed or a broken pipe: the exit code still tells
        pass


if __name__ == "__main__":
    sys.exit(main())
