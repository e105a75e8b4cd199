"""The ``neurodob`` command line: one front door, one sub-command per module in ``neurodob.commands``.

Each command module defines ``HELP`` (one line), ``configure(parser)`` and ``run(args) -> int``, and
imports heavy dependencies inside ``run`` so that ``neurodob --help`` stays fast. Every
:class:`~neurodob.errors.NeurodobError` ends the program with its one-line message and exit code 2.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys

COMMANDS = {
    "reproduce": "neurodob.commands.reproduce",
    "plant-check": "neurodob.commands.plant_check",
    "road": "neurodob.commands.road",
    "evaluate": "neurodob.commands.evaluate",
    "render": "neurodob.commands.render",
    "collect": "neurodob.commands.collect",
    "train": "neurodob.commands.train",
    "learn": "neurodob.commands.learn",
    "stability": "neurodob.commands.stability",
    "import-log": "neurodob.commands.import_log",
    "replay": "neurodob.commands.replay",
    "bench": "neurodob.commands.bench",
    "sweep": "neurodob.commands.sweep",
    "robustness": "neurodob.commands.robustness",
    "suite": "neurodob.commands.suite",
    "validate": "neurodob.commands.validate",
}


class _Parser(argparse.ArgumentParser):
    """Usage errors in one line (the usage block is one ``--help`` away), exit code 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="neurodob", description=__doc__.splitlines()[0])
    from neurodob import __version__
    parser.add_argument("--version", action="version", version=f"neurodob {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, modname in COMMANDS.items():
        try:
            mod = importlib.import_module(modname)
        except ModuleNotFoundError as exc:
            if exc.name != modname:
                raise
            continue
        p = sub.add_parser(name, help=mod.HELP, description=mod.HELP)
        mod.configure(p)
        p.set_defaults(_run=mod.run)
    return parser


def _stdout_is_broken() -> bool:
    """True when stdout is a pipe whose reader has gone (``neurodob road map1 --json | head``)."""
    import select

    try:
        fd = sys.stdout.fileno()
        poller = select.poll()
        poller.register(fd, select.POLLOUT)
        return any(ev & (select.POLLERR | select.POLLHUP) for _, ev in poller.poll(0))
    except (OSError, ValueError, AttributeError):
        return False


def _interrupted(exc: BaseException) -> bool:
    """True when a ``KeyboardInterrupt`` is in ``exc``'s chain of causes and contexts."""
    seen: set[int] = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def _escape_unencodable_output() -> None:
    """Text the terminal's encoding cannot show (a road named ``café`` under an ASCII-only locale) is
    printed escaped (``caf\\xe9``), as Python already does on stderr, instead of a UnicodeEncodeError."""
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None and getattr(stream, "errors", None) in ("strict", "surrogateescape"):
            try:
                reconfigure(errors="backslashreplace")
            except (ValueError, OSError, AttributeError):
                pass


def _honour_interrupts() -> None:
    """Ctrl-C (SIGINT) ends every command with exit 130, one line and nothing half-written, even when the
    parent started it with SIGINT ignored: a script's background job (``neurodob ... &``) inherits an ignored
    SIGINT from the non-interactive shell, and Python then leaves it ignored, so the run could not be stopped."""
    import signal

    try:
        if not callable(signal.getsignal(signal.SIGINT)):   # SIG_IGN or SIG_DFL: Python's handler instead
            signal.signal(signal.SIGINT, signal.default_int_handler)
    except (ValueError, OSError):   # not the main thread of the interpreter: its signals are not ours
        pass


def main(argv: list[str] | None = None) -> int:
    from neurodob.gl import choose_backend

    choose_backend()  # MUJOCO_GL=egl only when it is unset and no display is present: never forced
    _escape_unencodable_output()
    _honour_interrupts()
    from neurodob.errors import QUIET_MUJOCO_ENV, NeurodobError, one_line

    try:
        parser = build_parser()
    except KeyboardInterrupt:
        print("neurodob: interrupted", file=sys.stderr)
        return 130
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    name = f"neurodob {args.command}"
    # MuJoCo's raw warnings go nowhere (the plant counts them and raises one PlantDivergence line); set
    # when the first plant is built (neurodob.vehicle.plant.quiet_mujoco_warnings), so a command that
    # refuses its input early never imports MuJoCo
    os.environ[QUIET_MUJOCO_ENV] = "1"
    try:
        from neurodob.gl import backend_name

        backend_name()   # a MUJOCO_GL that MuJoCo would refuse at import is one line here, not a traceback
        return int(args._run(args) or 0)
    except NeurodobError as exc:
        if exc.file is None and exc.subject and getattr(args, exc.subject, None):
            exc = exc.in_file(getattr(args, exc.subject))
        print(f"{name}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{name}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError as exc:
        if _stdout_is_broken():  # the reader of our output left (`| head`): not an error
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            return 0
        print(f"{name}: error: {one_line(exc.filename or 'a pipe to a child process')}: broken pipe", file=sys.stderr)
        return 2
    except OSError as exc:  # a file operation outside the checked paths: still one line with the path
        where = one_line(str(exc.filename)) + ": " if exc.filename is not None else ""
        print(f"{name}: error: {where}{one_line(exc.strerror or str(exc))}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"{name}: error: out of memory", file=sys.stderr)
        return 2
    except Exception as exc:  # raised while a Ctrl-C unwound (a half-done lazy import): still the interrupt
        if _interrupted(exc):
            print(f"{name}: interrupted", file=sys.stderr)
            return 130
        raise


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
