"""The ``pcs`` command line.

Each subcommand is a thin wrapper around a function that returns data; the
wrapper writes JSON, CSV and figures.  Subcommands are registered by the
module that owns them (``register(subparsers)``), so this file stays a list.
"""

import argparse
import importlib
import sys

from pcs.errors import PcsError

__all__ = ["main", "build_parser"]

#: Modules that contribute subcommands, in help order.  Each has ``register(sub)``.
COMMAND_MODULES = (
    "pcs.codegen.cli",
    "pcs.commands",
    "pcs.plant.cli",
    "pcs.hil.cli",
    "pcs.hil.sweep",
)


#: Commands that report their own progress (per control step, per run): no bars inside them.
_OWN_PROGRESS = frozenset({"simulate", "sweep", "mpc-solve", "eco-levers"})


def _version():
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("pcs")
    except PackageNotFoundError:  # run from a source tree that is not installed
        return "unknown (not installed)"


def _add_verbosity(p):
    """``-v/--verbose`` and ``-q/--quiet`` on a subcommand (kept where the command declared its own)."""
    have = {opt for a in p._actions for opt in a.option_strings}
    if "--verbose" not in have:
        p.add_argument("-v", "--verbose", action="store_true",
                       help="more detail on stderr: effective arguments, tool output, timings (logging DEBUG)")
    if "--quiet" not in have:
        p.add_argument("-q", "--quiet", action="store_true",
                       help="only warnings and errors on stderr, no progress bars (logging WARNING)")


def build_parser():
    """Return the top-level argument parser with every subcommand registered."""
    parser = argparse.ArgumentParser(
        prog="pcs",
        description="Precision Cooling Strategy: code-generated NMPC for automotive A/C.",
    )
    parser.add_argument("--version", action="version", version=f"pcs {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue
            raise
        module.register(sub)
    for p in sub.choices.values():
        _add_verbosity(p)
    parser.pcs_subparsers = sub.choices  # name -> subparser (``--config`` reads a settings file against it)
    return parser


def main(argv=None):
    """Run the command line; return the process exit code."""
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    if getattr(args, "config", None):
        from pcs.settings import config_argv

        try:
            extra = config_argv(parser.pcs_subparsers[args.command], args.config)
        except PcsError as exc:
            print(f"pcs {args.command}: error: {exc}", file=sys.stderr)
            return 2
        try:
            parser.parse_args([args.command] + extra)  # the file's values alone, to name the file on an error
        except SystemExit:
            print(f"pcs {args.command}: error: in the settings file {args.config} (see above)", file=sys.stderr)
            raise
        i = argv.index(args.command)
        args = parser.parse_args(argv[:i + 1] + extra + argv[i + 1:])  # typed flags come last: they win
    from pcs import log
    from pcs.progress import reporting

    quiet = bool(getattr(args, "quiet", False))
    own = args.command in _OWN_PROGRESS
    try:
        with log.command(args.command, verbose=bool(getattr(args, "verbose", False)), quiet=quiet), \
                reporting(args.command, quiet=own or quiet):
            log.get("cli").debug("arguments: %s", " ".join(
                f"{k}={v}" for k, v in sorted(vars(args).items()) if k != "func"))
            rc = args.func(args)
    except PcsError as exc:
        print(f"pcs {args.command}: error: {exc}", file=sys.stderr)
        return 2
    return 0 if rc is None else int(rc)


if __name__ == "__main__":
    sys.exit(main())
