"""The ``shadelab`` command line.

Each command lives in its own module under :mod:`shadelab.surfaces.commands` and registers itself on
a Typer app (``register(app)``). User mistakes print one ``error: …`` line and exit with status 2;
nothing is written.

A fast start: a command module imports only Typer and the standard library at its top and its work
(NumPy, the registry, the analysis) inside its handler, so building the parser loads none of it; and
``shadelab COMMAND …`` builds the app with that one command (``shadelab --help`` and an unknown
command with all of them), so a run loads no other command's module.
"""

from __future__ import annotations

import functools
import importlib
import pkgutil
import sys

import typer

# Typer vendors its own Click; its exception classes are only importable from there (pinned version).
from typer._click import exceptions as click_exc

from shadelab.errors import ShadelabError
from shadelab.surfaces import commands

#: order of the commands in ``shadelab --help``; every module of :mod:`shadelab.surfaces.commands` is a
#: command (``register(app)``), those not listed come last in name order
ORDER = ("analyze", "render", "compare", "fit", "cost", "validate", "simplify", "models", "materials", "explore")

#: the command names, from the package's module names (nothing is imported to list them)
COMMANDS = tuple(sorted((m.name for m in pkgutil.iter_modules(commands.__path__)),
                        key=lambda n: (ORDER.index(n) if n in ORDER else len(ORDER), n)))


@functools.cache
def build_app(names: tuple[str, ...] = COMMANDS) -> typer.Typer:
    """The Typer app with the commands ``names`` (default: all) registered, in that order."""
    app = typer.Typer(
        name="shadelab",
        help="Analysis of lighting models: render, compare, fit, cost and simplify BRDFs.",
        add_completion=False,
        no_args_is_help=True,
        pretty_exceptions_enable=False,
        rich_markup_mode=None,
    )

    @app.callback()
    def _group() -> None:
        pass  # a group even with one command registered: ``shadelab render …`` keeps its first word

    for name in names:
        importlib.import_module(f"{commands.__name__}.{name}").register(app)
    return app


def __getattr__(name: str):
    if name == "app":  # the whole app, as this module's ``app`` (built on first use)
        return build_app()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def command_help(name: str, prog_name: str | None = None) -> str:
    """The text of ``shadelab NAME --help``, formatted by Click as the option would, without parsing a
    command line: Typer coerces every parsed option (``--help`` too) through Pydantic, whose import
    costs more than the rest of the start together, so ``main`` answers ``shadelab NAME --help`` here."""
    from typer._click.core import Context
    from typer._click.utils import _detect_program_name

    group = typer.main.get_command(build_app((name,)))
    root = Context(group, info_name=prog_name or _detect_program_name())
    command = group.get_command(root, name)
    return Context(command, info_name=name, parent=root).get_help()


def _app_for(args: list[str]) -> typer.Typer:
    """The app for a command line: only its command's module when the first word names one."""
    return build_app((args[0],)) if args and args[0] in COMMANDS else build_app()


def fail(message: str) -> None:
    """Print one error line and exit with status 2."""
    print(f"error: {message}", file=sys.stderr)
    raise SystemExit(2)


def main(argv: list[str] | None = None) -> None:
    """Entry point of the console script.

    NumPy's floating-point RuntimeWarnings (overflow to inf, 0/0 in a guarded branch of ``np.where``)
    are not shown: every formula guards its blow-ups and every output is checked, so they are noise on
    the user's terminal. NumPy's default error state reports them as ``RuntimeWarning`` through
    :mod:`warnings`, which the filter below silences, so NumPy need not be imported here (``--help``
    loads no NumPy; each command imports its own work). An ``OSError`` that reaches here (a write that
    failed: full disk, read-only file system) is one error line too, with exit status 2."""
    import warnings

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            args = sys.argv[1:] if argv is None else list(argv)
            if len(args) == 2 and args[0] in COMMANDS and args[1] == "--help":
                typer.echo(command_help(args[0]))
                return  # as Typer's --help returns when not standalone
            _app_for(args)(args=args, standalone_mode=False)
    except ShadelabError as exc:
        fail(str(exc))
    except OSError as exc:
        where = f" {exc.filename}" if getattr(exc, "filename", None) else ""
        fail(f"cannot write or read{where}: {exc.strerror or exc}")
    except RecursionError:
        fail("input nested too deeply")
    except click_exc.NoArgsIsHelpError as exc:
        print(exc.ctx.get_help() if exc.ctx else "", file=sys.stderr)
        raise SystemExit(2) from None
    except click_exc.UsageError as exc:
        fail(exc.format_message().replace("\n", " "))
    except typer.Abort:
        print("aborted", file=sys.stderr)
        raise SystemExit(130) from None
    except typer.Exit as exc:
        raise SystemExit(exc.exit_code) from None
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        raise SystemExit(130) from None


def _only_idle_threads() -> bool:
    """Whether no thread is left but this one, daemons and the kernels' pool threads (idle once
    :func:`main` has returned)."""
    import threading

    return all(t is threading.main_thread() or t.daemon or t.name.startswith("shadelab-kernel")
               for t in threading.enumerate())


def entry() -> None:
    """The console script: :func:`main`, then a quick exit.

    Once a command has returned and only this thread is left, the exit handlers run (logging, temporary
    folders, ``atexit``) and the process ends without the interpreter's own teardown of its ≈ 1,500
    modules, Numba's compiled code and LLVM, which writes nothing and took ≈ 1 s after a report (measured
    2026-12-21, AMD EPYC: a tenth of ``analyze --quick``). Where a thread is still at work, or the exit
    handlers cannot be run first, the exit is the usual one."""
    import atexit
    import os

    try:
        main()
        code = 0
    except SystemExit as exc:
        code = exc.code
    run_handlers = getattr(atexit, "_run_exitfuncs", None)
    if run_handlers is None or not _only_idle_threads():
        raise SystemExit(code)
    if code is None:
        code = 0
    elif not isinstance(code, int):  # as Python does: the message on stderr, status 1
        print(code, file=sys.stderr)
        code = 1
    run_handlers()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe (``shadelab … | head``): nothing more to say
            pass
    os._exit(code)


if __name__ == "__main__":
    entry()
