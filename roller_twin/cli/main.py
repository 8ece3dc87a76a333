"""`roller-twin` command line: one subcommand per module in roller_twin.cli.

Each subcommand module defines ``NAME``, ``HELP``, ``add_arguments(parser)`` and
``run(args) -> int``. Modules are imported lazily so `roller-twin --help` stays fast.
Errors a user can fix (bad input file, bad parameter) print one line and exit non-zero:
1 error, 2 command-line syntax (argparse), 3 damaged input processed (roller_twin.errors).
"""
from __future__ import annotations

import argparse
import importlib
import sys

# subcommand name -> module (roller_twin.cli.<module>)
SUBCOMMANDS = {
    "sweep": "sweep",
    "transient": "transient",
    "paper": "paper",
    "replay": "replay",
    "play": "play",
    "import-csv": "import_csv",
    "record": "record",
    "recover": "recover",
    "demo": "demo",
    "map": "map",
    "correlate": "correlate",
    "site": "site",
    "study": "study",
    "replay-many": "replay_many",
    "info": "info",
    "bridge": "bridge",
}


def _load(module: str):
    return importlib.import_module(f"roller_twin.cli.{module}")


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="roller-twin",
                                     description="Digital twin of a vibratory roller compactor.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module in SUBCOMMANDS.items():
        if only is not None and name != only:
            # cheap placeholder entry so `--help` lists every command without importing it
            sub.add_parser(name, add_help=False)
            continue
        try:
            mod = _load(module)
        except ModuleNotFoundError as exc:
            if exc.name and exc.name.startswith("roller_twin.cli"):
                continue  # subcommand not available in this build
            raise
        p = sub.add_parser(name, help=mod.HELP.replace("%", "%%"), description=mod.HELP)  # help is %-formatted
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    from .options import negative_values
    argv = negative_values(sys.argv[1:] if argv is None else argv)   # --target-ks -5e6
    command = next((a for a in argv if not a.startswith("-")), None)
    parser = build_parser(command if command in SUBCOMMANDS else None)
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 0 if command is None else 2
    from ..errors import EXIT_ERROR, EXIT_INTERRUPTED
    from ..signals import install_sigterm_handler
    install_sigterm_handler()   # SIGTERM like Ctrl-C: outputs are discarded, not left half-written
    try:
        return int(args._run(args) or 0)
    except KeyboardInterrupt:
        print("roller-twin: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (ValueError, OSError) as exc:
        # user-fixable problems get one clear line, no traceback (exit status: roller_twin.errors)
        msg = str(exc).strip() or exc.__class__.__name__
        print(f"roller-twin {command}: error: {msg}", file=sys.stderr)
        return EXIT_ERROR


if __name__ == "__main__":
    sys.exit(main())
