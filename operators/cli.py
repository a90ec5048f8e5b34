"""``blender -b file.blend --command freeform <subcommand> [args...]``.

Subcommands come from the action modules' ``cli_commands`` (see ``operators/__init__``);
each is a :class:`Command`. A subcommand's ``run(args)`` returns an exit code, raises
:class:`CommandError` for a failure the user can fix, and may print progress to stdout.

Every failure ends as one line on stderr and a non-zero exit code, never a traceback
(set ``FREEFORM_TRACEBACK=1`` to see one while developing). Exit codes:
0 success, 1 the command failed, 2 bad arguments, 3 bundled packages could not be loaded.

The pip ``bpy`` module has no Blender executable, so ``./run demo`` calls :func:`main`
from Python after registering the add-on (``tools/headless.py``).
"""
import argparse
import os
import sys
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import bpy

PROG = "blender --command freeform"

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2
EXIT_MISSING_WHEELS = 3


@dataclass(frozen=True)
class Command:
    """One subcommand: ``add_arguments(parser)`` declares its options, ``run(args)``
    does the work and returns an exit code."""
    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


class CommandError(Exception):
    """A failure the user can act on; its message is printed as the one error line."""


def blend_files(items):
    """The .blend files named by ``--files`` items (files, or folders of them, sorted);
    raises ``CommandError`` for a missing item or when none is found."""
    files = []
    for item in items:
        path = Path(item)
        if path.is_dir():
            files += sorted(p for p in path.iterdir() if p.suffix == ".blend")
        elif path.is_file():
            files.append(path)
        else:
            raise CommandError(f"no such file or folder: {item!r}")
    if not files:
        raise CommandError("no .blend files in " + ", ".join(map(repr, items)))
    return files


def named_objects(names, where=None):
    """The objects called ``names`` (a subcommand's ``--objects``), in that order; a
    CommandError naming every missing one (prefixed by ``where``, e.g. the file)."""
    missing = [n for n in names if n not in bpy.data.objects]
    if missing:
        prefix = f"{where}: " if where else ""
        raise CommandError(f"{prefix}no object named {', '.join(map(repr, missing))}")
    return [bpy.data.objects[n] for n in names]


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    """argparse that raises instead of printing usage and exiting on bad arguments."""

    def error(self, message):
        raise _UsageError(f"{message} (see '{self.prog} --help')")


def build_parser(commands):
    parser = _Parser(prog=PROG, description="Freeform: exact analysis of NURBS surfaces.")
    sub = parser.add_subparsers(dest="command", metavar="SUBCOMMAND")
    for command in commands:
        command_parser = sub.add_parser(command.name, help=command.help, description=command.help)
        command.add_arguments(command_parser)
        command_parser.set_defaults(_command=command)
    return parser


def _fail(message, code):
    print(f"freeform: error: {message}", file=sys.stderr, flush=True)
    return code


def main(argv):
    """Entry point registered with ``bpy.utils.register_cli_command``: returns the exit code."""
    from . import cli_commands, missing_wheels

    argv = list(argv)
    if missing_wheels:
        return _fail("bundled Python packages failed to import ("
                     + "; ".join(missing_wheels)
                     + "); reinstall the Freeform build for this platform", EXIT_MISSING_WHEELS)
    parser = build_parser(cli_commands())
    try:
        args = parser.parse_args(argv)
    except _UsageError as error:
        return _fail(str(error), EXIT_USAGE)
    except SystemExit as done:  # --help
        return done.code if isinstance(done.code, int) else EXIT_OK
    if args.command is None:
        parser.print_help()
        return _fail(f"no subcommand given (see '{PROG} --help')", EXIT_USAGE)
    command = args._command
    try:
        code = command.run(args)
    except CommandError as error:
        return _fail(f"{command.name}: {error}", EXIT_FAILED)
    except KeyboardInterrupt:
        return _fail(f"{command.name}: interrupted", EXIT_FAILED)
    except MemoryError as error:  # core.budget.WorkBudgetExceeded, or a real one
        _forget(error)
        return _fail(f"{command.name}: {error or 'out of memory'}", EXIT_FAILED)
    except Exception as error:
        if os.environ.get("FREEFORM_TRACEBACK"):
            traceback.print_exc()
        message = f"{command.name}: {type(error).__name__}: {error}".splitlines()[0]
        _forget(error)
        return _fail(message, EXIT_FAILED)
    finally:
        sys.stdout.flush()
    code = EXIT_OK if code is None else int(code)
    if code != EXIT_OK:  # every non-zero exit says why, in one line
        return _fail(f"{command.name}: failed (exit code {code})", code)
    return code


def _forget(error):
    """Drop the failed call's frames (``core.budget.forget``): nothing large stays alive."""
    from ..core import budget

    budget.forget(error)
