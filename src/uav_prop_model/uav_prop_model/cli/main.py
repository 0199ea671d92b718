"""``uav_prop``: one command for the whole suite (the ``python -m`` entry points stay).

Each subcommand hands its arguments to the module that implements it; ``uav_prop SUB --help``
shows that module's own options. ``--quiet`` (before or after the subcommand) silences the
progress bars of the long runs (offline, bench, reproduce, soak) for scripts.
"""
from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import re
import sys
from pathlib import Path

from ..bags.importers import importer_for
from ..interrupt import caught

# name -> (module:function, one-line help); the order is the help's
COMMANDS = {
    "demo": ("uav_prop_model.cli.demo:main",
             "fly a mission through the full DDS graph, report in out/demo/ (make demo)"),
    "bringup": ("uav_prop_model.cli.bringup:main",
                "run the nodes (all, or --only propulsion_node,estimator_node) in one process"),
    "dash": ("uav_prop_model.cli.dash:main",
             "live terminal dashboard of a running graph (--domain-id N)"),
    "echo": ("uav_prop_model.cli.echo:main",
             "print a topic like ros2 topic echo (--once, --field a.b)"),
    "replay": ("uav_prop_model.bags.replay:main", "play a bag into the graph"),
    "record": ("uav_prop_model.bags.record:main", "record topics into a rosbag2/MCAP bag"),
    "offline": ("uav_prop_model.cli.offline:main",
                "run propulsion + estimator over a bag, no DDS (bag + report out)"),
    "report": ("uav_prop_model.report.html:main",
               "flight report of a bag: one HTML file with the plots and events, + PNGs"),
    "import": ("uav_prop_model.cli.main:import_log",
               "convert a PX4 .ulg, ArduPilot .bin/.tlog or flight CSV log into a uav_prop bag"),
    "fleet": ("uav_prop_model.cli.fleet:main",
              "many logs on Dask: import + offline + metrics, fleet table, pack health"),
    "calibrate": ("uav_prop_model.cli.calibrate:main",
                  "fit an aircraft's power-model terms to its flights (writes its description)"),
    "bench": ("uav_prop_model.bench.__main__:main",
              "accuracy and speed against other estimators (make bench)"),
    "reproduce": ("uav_prop_model.bench.reproduce:main",
                  "the paper's figures and comparison (make reproduce)"),
    "soak": ("uav_prop_model.bench.soak:main", "long fuzz + simulated flight (make soak)"),
}
# subcommands whose module imports rclpy/numpy/matplotlib at its top: their parser lives in a
# module that does not, and answers -h/--help before the subcommand's module is imported
LIGHT_PARSERS = {"demo": "uav_prop_model.cli.demo_args:parse_args",
                 "reproduce": "uav_prop_model.bench.command_lines:parse_reproduce_args",
                 "soak": "uav_prop_model.bench.command_lines:parse_soak_args"}
EPILOG = """\
a session, from the demo to the report:
  make demo SPEED=10              # terminal 1: prints "DDS domain N"
  uav_prop dash --domain-id N     # terminal 2: live dashboard
  uav_prop report out/demo/bag    # after the run: out/demo/bag_report/report.html

  uav_prop SUBCOMMAND --help      # the options of each subcommand
"""


def package_version() -> str:
    """The package's version: its one home is package.xml (setup.py reads it too), beside the
    sources; an installed copy without it answers from the distribution's metadata."""
    xml = Path(__file__).resolve().parents[2] / "package.xml"
    if xml.is_file():
        found = re.search(r"<version>\s*([^<\s]+)\s*</version>", xml.read_text())
        if found:
            return found.group(1)
    from importlib import metadata
    try:
        return metadata.version("uav_prop_model")
    except metadata.PackageNotFoundError:
        return "unknown"


_ROLE = re.compile(r":[a-z]+:`(~?)\.*([^`<]*?)\s*(?:<[^>]*>)?`")
_LITERAL = re.compile(r"``([^`]+?)``|`([^`\n]+)`")
_EMPHASIS = re.compile(r"(?<![\w*])\*\*?(\S(?:[^*\n]*\S)?)\*?\*(?![\w*])")


def plain(text: str) -> str:
    """Help text without reStructuredText markup (the module docstrings are RST): roles
    ``:func:`~a.b.c``` -> ``c``, literals ````x```` and ```x``` -> ``x``, ``*x*`` -> ``x``."""
    text = _ROLE.sub(lambda m: m.group(2).rsplit(".", 1)[-1] if m.group(1) else m.group(2),
                     text)
    text = _LITERAL.sub(lambda m: m.group(1) or m.group(2), text)
    return _EMPHASIS.sub(r"\1", text)


class _PlainText:
    """Formatter mixin: descriptions, epilogs and option helps through :func:`plain`."""

    def _format_text(self, text):
        return super()._format_text(plain(text))

    def _expand_help(self, action):
        return plain(super()._expand_help(action))


_PLAIN: dict[type, type] = {}


def plain_formatter(cls: type = argparse.HelpFormatter) -> type:
    """``cls`` (an argparse formatter class) that prints its texts without markup."""
    if issubclass(cls, _PlainText):
        return cls
    if cls not in _PLAIN:
        _PLAIN[cls] = type("Plain" + cls.__name__, (_PlainText, cls), {})
    return _PLAIN[cls]


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="uav_prop", description="uav_prop: battery SOC, endurance and range of an "
        "electric UAV (ROS 2 node suite): run, watch, record, analyse.",
        formatter_class=plain_formatter(argparse.RawDescriptionHelpFormatter), epilog=EPILOG)
    ap.add_argument("-V", "--version", action="version",
                    version=f"uav_prop {package_version()}")
    ap.add_argument("--quiet", action="store_true", help="no progress bars (for scripts)")
    sub = ap.add_subparsers(dest="command", metavar="SUBCOMMAND")
    for name, (_, text) in COMMANDS.items():
        sub.add_parser(name, help=text, add_help=False)
    return ap


@contextlib.contextmanager
def _prog(name: str):
    """Parsers made while a subcommand runs call themselves ``uav_prop NAME`` in usage/help
    (the modules give their ``python -m`` name otherwise) and print their texts without the
    docstrings' markup (:func:`plain_formatter`)."""
    init = argparse.ArgumentParser.__init__

    def patched(self, *args, **kwargs):
        kwargs["prog"] = f"uav_prop {name}"
        kwargs["formatter_class"] = plain_formatter(
            kwargs.get("formatter_class", argparse.HelpFormatter))
        init(self, *args, **kwargs)
    argparse.ArgumentParser.__init__ = patched
    try:
        yield
    finally:
        argparse.ArgumentParser.__init__ = init


def _load(target: str):
    mod, _, fn = target.partition(":")
    return getattr(importlib.import_module(mod), fn)


def import_log(argv: list[str] | None = None) -> int:
    """``uav_prop import LOG [converter options]``: pick the converter by the file suffix
    (or, for a folder, by its files)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    logs = [a for a in argv if not a.startswith("-") and importer_for(a) is not None]
    asked = argv[:1] in (["-h"], ["--help"])
    if not logs or asked:
        print("usage: uav_prop import LOG --out BAG [options of the converter]\n\n"
              "Convert a flight log into a uav_prop bag (then: uav_prop offline / report).\n"
              "  .ulg         PX4 ULog            -> uav_prop_model.bags.ulog\n"
              "  .bin, .tlog  ArduPilot DataFlash / MAVLink telemetry log\n"
              "                                   -> uav_prop_model.bags.mavlog\n"
              "  .csv, DIR    DJI M100 flight CSV, PX4 ulog2csv export folder\n"
              "                                   -> uav_prop_model.bags.flight_csv\n"
              "'uav_prop import LOG --help' shows the converter's options.",
              file=sys.stdout if asked else sys.stderr)
        return 0 if asked else 2
    module = importer_for(logs[0])
    try:
        fn = importlib.import_module(module).main
    except ModuleNotFoundError as exc:
        if exc.name not in (module, module.rsplit(".", 1)[0]):
            raise
        print(f"error: the converter for {os.path.splitext(logs[0])[1]} logs ({module}) is "
              "not installed in this version of uav_prop", file=sys.stderr)
        return 2
    return int(fn(argv) or 0)


def _asks_help(argv: list[str]) -> bool:
    """-h/--help among the arguments (before a ``--``)."""
    head = argv[:argv.index("--")] if "--" in argv else argv
    return "-h" in head or "--help" in head


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = build_parser()
    # the subcommand's own arguments are everything after its name (parsed by its module)
    idx = next((i for i, a in enumerate(argv) if a in COMMANDS), None)
    head, rest = (argv, []) if idx is None else (argv[:idx + 1], argv[idx + 1:])
    args = ap.parse_args(head)
    if args.command is None:
        ap.print_help()
        return 0
    if "--quiet" in rest and args.command in ("offline", "bench", "reproduce", "soak"):
        rest = [a for a in rest if a != "--quiet"]
        args.quiet = True
    if args.quiet:
        from ..progress import QUIET_ENV
        os.environ[QUIET_ENV] = "1"
    # the demo's Ctrl-C is a flag from its import on: it closes the bag, writes the summary
    guard = caught() if args.command == "demo" else contextlib.nullcontext()
    try:
        with guard, _prog(args.command):
            if args.command in LIGHT_PARSERS and _asks_help(rest):
                _load(LIGHT_PARSERS[args.command])(rest)     # prints the help, exits 0
            rc = _load(COMMANDS[args.command][0])(rest)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    return int(rc or 0)


if __name__ == "__main__":
    sys.exit(main())
