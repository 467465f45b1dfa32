"""Shared command-line plumbing: dataclass configs become flags, errors become one clear line."""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import re
import sys
import typing
from typing import Callable

_FIELD_COMMENT = re.compile(r"^\s+(\w+):[^#]*#\s*(.+)$")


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
    except (ValueError, FileNotFoundError, FloatingPointError) as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        print("interrupted; rerun with --resume to continue from the last checkpoint", file=sys.stderr)
        sys.exit(130)
