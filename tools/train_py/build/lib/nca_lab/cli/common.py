"""Shared command-line plumbing: dataclass configs become flags, errors become one clear line."""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import os
import re
import sys
import typing
from pathlib import Path
from typing import Callable

from ..job_runner import JobRunnerError

_FIELD_COMMENT = re.compile(r"^\s+(\w+):[^#]*#\s*(.+)$")


class Parser(argparse.ArgumentParser):
    """argparse whose errors are one line (`error: ...`, exit 2), like every other error of a command."""

    def error(self, message: str) -> typing.NoReturn:
        # The message quotes what was typed: a control character in it (a stray \r) is shown escaped, on the one line.
        shown = "".join(c if c.isprintable() else repr(c)[1:-1] for c in message)
        print(f"error: {shown} (see {self.prog} --help)", file=sys.stderr)
        sys.exit(2)


def check_output_dir(path: str | Path, flag: str) -> Path:
    """Refuse an output folder that cannot be one before any work starts: a file, a folder under
    a file, or one in a place we may not write. Nothing is created here."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ValueError(f"{flag} {p} is a file, not a folder")
    existing = p
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise ValueError(f"{flag} {p} cannot be made: {existing} is a file")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ValueError(f"{flag} {p} cannot be written: {existing} is not writable")
    return p


def field_help(cls: type) -> dict[str, str]:
    """The comment after each field of a dataclass: the config's documentation, kept in one place."""
    return {m.group(1): m.group(2) for line in inspect.getsource(cls).splitlines() if (m := _FIELD_COMMENT.match(line))}


def _positive_or_any(kind: type) -> Callable[[str], object]:
    def parse(text: str) -> object:
        try:
            return kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {kind.__name__}, got {text!r}") from None

    return parse


def add_dataclass_flags(parser: argparse.ArgumentParser, cls: type, skip: tuple[str, ...] = ()) -> None:
    """One --flag per field, with its default and its comment as help."""
    helps = field_help(cls)
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if f.name in skip:
            continue
        flag = "--" + f.name.replace("_", "-")
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
        hint = hints[f.name]
        help_text = f"{helps.get(f.name, '')} (default: {default})"
        if hint is bool:
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, default=default, help=help_text)
        elif typing.get_origin(hint) in (tuple, list):
            inner = typing.get_args(hint)[0]
            parser.add_argument(flag, type=_positive_or_any(inner), nargs="+", default=default, help=help_text)
        else:
            kinds = [k for k in typing.get_args(hint) if k is not type(None)] or [hint]
            parser.add_argument(flag, type=_positive_or_any(kinds[0]), default=default, help=help_text)


def config_from_args(cls: type, args: argparse.Namespace, **extra):
    values = {f.name: getattr(args, f.name) for f in dataclasses.fields(cls) if hasattr(args, f.name)}
    for f in dataclasses.fields(cls):
        if typing.get_origin(typing.get_type_hints(cls)[f.name]) is tuple and f.name in values:
            values[f.name] = tuple(values[f.name])
    values.update(extra)
    return cls(**values)


def run_cli(main: Callable[[], None]) -> None:
    """Run a command; expected failures (bad input) print one line and exit 2, not a traceback."""
    try:
        main()
    except (ValueError, OSError, FloatingPointError, JobRunnerError) as e:  # OSError: files missing, unwritable, a full disk
        print(f"error: {_one_line(e)}", file=sys.stderr)
        sys.exit(2)
    except MemoryError:
        print("error: out of memory; lower the sizes (--size, --runs, --pool-size, --batch-size)", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        print("interrupted; rerun with --resume to continue from the last checkpoint", file=sys.stderr)
        sys.exit(130)


def _one_line(e: Exception) -> str:
    return " ".join(str(e).split()) or type(e).__name__
