"""Command line: ``ftcgen FILE`` (= ``ftcgen generate FILE``), ``check``, ``simulate``, ``sweep``.

Exit codes: 0 success, 1 a design check failed, 2 bad input (one line on stderr).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import NoReturn, Sequence

from ftcgen.errors import InputError

EXIT_OK, EXIT_CHECK_FAILED, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3
COMMANDS = ("generate", "check", "simulate", "report", "sweep", "design")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise InputError("usage", message)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="ftcgen", description="Generate and verify finite-time tracking controllers in C99.")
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
    sim.add_argument("--plot", type=Path, metavar="OUT.png")
    sim.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE")
    rep = sub.add_parser("report", help="Cortex-M4F flash, RAM, stack and instructions per step")
    rep.add_argument("file", type=Path)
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
    dsg = sub.add_parser("design", help="gains from closed-loop poles or a pole pattern; prints the controller: block",
                         description="Compute K so that the tau = 0 law, linearised where `check` linearises, has the "
                                     "given closed-loop poles (SPEC Sec. 10). -o writes the whole model file with the "
                                     "new K (YAML comments of the input are not kept).")
    dsg.add_argument("file", type=Path)
    dsg.add_argument("--closed-loop-poles", metavar="LIST", help="YAML list, e.g. '[-20, [-15, 5], [-15, -5]]' (rad/s)")
    dsg.add_argument("--pattern", choices=("repeated", "butterworth", "bessel"), help="pole pattern of --bandwidth")
    dsg.add_argument("--bandwidth", metavar="W|max", help="pattern bandwidth in rad/s, or max: the fastest the rate allows")
    dsg.add_argument("--max-radius", type=float, default=0.9, metavar="R",
                     help="largest ZOH spectral radius for --bandwidth max (default 0.9)")
    dsg.add_argument("-o", "--output", type=Path, metavar="NEW.yaml", help="write the model file with the new K")
    dsg.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE")
    return parser


def _design(args: argparse.Namespace) -> int:
    from ftcgen.design.synthesis import design_command

    print(design_command(args.file, args.set, args.closed_loop_poles, args.pattern, args.bandwidth,
                         args.max_radius, args.output))
    return EXIT_OK


def _generate(args: argparse.Namespace) -> int:
    from ftcgen.pipeline import generate_file
    from ftcgen.codegen.writer import write_files

    files = generate_file(args.file, args.set)
    for path in write_files(args.output, files):
        print(path)
    return EXIT_OK


def _check(args: argparse.Namespace) -> int:
    import json

    from ftcgen.design.check import check_design
    from ftcgen.pipeline import load_model

    report = check_design(load_model(args.file, args.set))
    print(json.dumps(report.as_dict(), indent=2) if args.json else report.text())
    return EXIT_OK if report.ok else EXIT_CHECK_FAILED


def _simulate(args: argparse.Namespace) -> int:
    from ftcgen.pipeline import load_model
    from ftcgen.sim.simulate import json_text, result_json, simulate_model
    from ftcgen.codegen.writer import write_files

    model = load_model(args.file, args.set)
    for flag, target in (("--json", args.json), ("--plot", args.plot)):
        if target is not None and not target.parent.is_dir():
            raise InputError(flag, f"directory {target.parent} does not exist")
    trace = simulate_model(model)
    data = result_json(model, trace, args.set)
    if args.json:
        write_files(args.json.parent, {args.json.name: json_text(data)})
    if args.plot:
        from ftcgen.sim.plots import plot_runs

        plot_runs([(f"{model.baseline.law.value} tau={model.controller.tau:g} ell={model.controller.ell:g}", trace)],
                  args.plot, title=model.name)
    for key, value in data["metrics"].items():
        print(f"{key}: {value}")
    return EXIT_OK


def _report(args: argparse.Namespace) -> int:
    from ftcgen.firmware.toolchain import FirmwareError
    from ftcgen.pipeline import load_model
    from ftcgen.firmware.report import report_text

    load_model(args.file)  # bad input is reported as such before any tool runs
    try:
        print(report_text(str(args.file)))
    except FirmwareError as exc:
        raise InputError("report", str(exc).splitlines()[0]) from None
    return EXIT_OK


def _sweep(args: argparse.Namespace) -> int:
    from ftcgen.sim.sweep_output import sweep_main

    sweep_main(args.file, args.grid, args.set, args.jobs, args.out, args.plot, args.metric)
    return EXIT_OK


HANDLERS = {"generate": _generate, "check": _check, "simulate": _simulate, "report": _report, "sweep": _sweep,
            "design": _design}


def main(argv: Sequence[str] | None = None) -> int:
    args_list = list(sys.argv[1:] if argv is None else argv)
    if args_list and args_list[0] not in COMMANDS and not args_list[0].startswith("-"):
        args_list.insert(0, "generate")
    try:
        args = build_parser().parse_args(args_list)
        return HANDLERS[args.command](args)
    except InputError as exc:
        print(f"ftcgen: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("ftcgen: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug, but never a traceback for the user
        print(f"ftcgen: internal error ({type(exc).__name__}: {exc}); please report it", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
