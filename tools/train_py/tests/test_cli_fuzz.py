"""Property-based fuzz (hypothesis) of nca-eval's and nca-export's argument vectors: any mix of
their flags with edgy values, junk tokens among them. A command either does its work (exit 0)
or refuses with exactly one `error: ...` line and exit 2, writing nothing; never a traceback,
never a hang. Bounded: a few dozen examples per command, the valid values kept small so a run
that is accepted stays a tiny one."""

from __future__ import annotations

import sys
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nca_lab.cli import evaluate as eval_cli
from nca_lab.cli import export as export_cli
from nca_lab.output_lock import LOCK_NAME
from conftest import TINY_EVAL

EDGY = ["", " ", "0", "-1", "1e309", "nan", "inf", "-inf", "1.5", "abc", "--", "-", "1e-300", "99999999999", "/", "\x00", "é", "2"]
junk = st.one_of(st.sampled_from(EDGY), st.text(max_size=8))

# (flag, small valid values): the fuzz mixes these with the edgy values above.
EVAL_FLAGS = {
    "--horizon": ["2", "1"], "--window": ["1"], "--loss-every": ["1"], "--runs": ["1"], "--size": ["16"], "--seed": ["0", "3"],
    "--solvers": ["euler", "heun", "rk9"], "--dts": ["1", "0.5"], "--rtol": ["1e-3"], "--divergence-bound": ["10"], "--device": ["cpu"],
    "--batch-cells": ["4096"], "--field-impl": ["auto", "gpu"],
}  # fmt: skip
EXPORT_FLAGS = {"--noise-level": ["0.1", "1.0"], "--solver": ["euler", "rk4", "rk9"], "--laplacian-split": ["noise-nca", "bad"], "--texture": ["x.jpg"]}


def argument_vectors(flags: dict[str, list[str]]) -> st.SearchStrategy[list[str]]:
    """Flags with a valid or an edgy value (or none), in any order, with junk tokens among them."""
    pair = st.sampled_from(sorted(flags)).flatmap(lambda f: st.one_of(st.sampled_from(flags[f]), junk).map(lambda v: [f, v]))
    lone = st.one_of(st.sampled_from(sorted(flags)), junk).map(lambda t: [t])
    return st.lists(st.one_of(pair, pair, lone), max_size=5).map(lambda parts: [t for p in parts for t in p])


def run_in_process(main, argv: list[str], capsys) -> tuple[int, str]:
    """Runs a CLI with argv; returns its exit code and stderr. Any exception but SystemExit fails the test."""
    old = sys.argv
    sys.argv = ["prog", *argv]
    try:
        main()
        code = 0
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else 1
    finally:
        sys.argv = old
    return code, capsys.readouterr().err.strip()


def assert_ran_or_refused(code: int, err: str, out: Path, argv: list[str]) -> None:
    assert code in (0, 2), f"exit {code} for {argv!r}: {err}"
    if code == 2:
        assert len(err.splitlines()) == 1 and err.startswith("error: "), f"{argv!r}: {err!r}"
        # The folder's lock (output_lock.py) is not output: a refused run may leave it, and nothing else.
        written = sorted(p.name for p in out.iterdir() if p.name != LOCK_NAME) if out.exists() else []
        assert written == [], f"{argv!r} was refused but wrote {written}"


FUZZ = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow], derandomize=True)


@FUZZ
@given(extra=argument_vectors(EVAL_FLAGS))
def test_nca_eval_runs_or_refuses_in_one_line(trained, textures_dir, tmp_path_factory, capsys, extra):
    out = tmp_path_factory.mktemp("fuzz-eval") / "out"
    argv = [str(trained / "export"), *TINY_EVAL, "--textures-dir", str(textures_dir), "--out", str(out), *extra]
    code, err = run_in_process(eval_cli.main, argv, capsys)
    assert_ran_or_refused(code, err, out, argv)


@FUZZ
@given(extra=argument_vectors(EXPORT_FLAGS))
def test_nca_export_runs_or_refuses_in_one_line(trained, tmp_path_factory, capsys, extra):
    out = tmp_path_factory.mktemp("fuzz-export") / "model"
    argv = [str(trained / "checkpoint.pt"), "--out", str(out), *extra]
    code, err = run_in_process(export_cli.main, argv, capsys)
    assert_ran_or_refused(code, err, out, argv)
