"""Blending two models in the field (nca_lab/blend.py, docs/method.md "Blending two models"):
ds/dt = (1 - a) f1 + a f2. The ends of the amount are each model alone, the field is linear in
the amount per cell, a map blends cell by cell, bad pairs and amounts are refused, and the golden
fixture the browser engines are held to (tests/fixtures/golden-blend/) is what this code writes."""

from __future__ import annotations

import base64
import json

import numpy as np
import pytest
import torch

from nca_lab.blend import blended_field, blended_rollout, check_amount
from nca_lab.fixtures import BLEND_CASES, GOLDEN_HEIGHT, GOLDEN_SEED, GOLDEN_STEPS, GOLDEN_WIDTH, blend_amount_map, blend_partner, golden_model
from nca_lab.model import NCAConfig, NoiseNCA
from nca_lab.tableaux import TABLEAUX

from conftest import REPO

SHAPE = (1, 12, GOLDEN_HEIGHT, GOLDEN_WIDTH)


def _decode(data: str, shape) -> torch.Tensor:
    return torch.from_numpy(np.frombuffer(base64.b64decode(data), "<f4").copy()).view(*shape)


@pytest.fixture(scope="module")
def pair():
    first, second = golden_model(), blend_partner()
    return first, second, first.seed(GOLDEN_SEED, 1, GOLDEN_HEIGHT, GOLDEN_WIDTH)


def test_the_ends_of_the_amount_are_each_model_alone(pair):
    first, second, s = pair
    with torch.no_grad():
        for amount, alone in ((0.0, first), (1.0, second)):
            blended = blended_rollout(first, second, amount, s, TABLEAUX["heun"], 0.5, 3)
            assert torch.equal(blended, alone.rollout(s, TABLEAUX["heun"], 0.5, 3).contiguous()), amount


def test_the_field_is_linear_in_the_amount_and_a_map_blends_cell_by_cell(pair):
    first, second, s = pair
    with torch.no_grad():
        f1, f2 = first.field(s), second.field(s)
        torch.testing.assert_close(blended_field(first, second, 0.25, s), 0.75 * f1 + 0.25 * f2)
        disc = blend_amount_map("disc")
        mixed = blended_field(first, second, disc, s)
        inside = disc[0, 0].bool()
        torch.testing.assert_close(mixed[..., inside], f2[..., inside])
        torch.testing.assert_close(mixed[..., ~inside], f1[..., ~inside])


def test_a_pair_of_other_channel_counts_and_amounts_outside_0_1_are_refused(pair):
    first, _second, s = pair
    other = NoiseNCA(NCAConfig(8, 48, 1.0))
    with pytest.raises(ValueError, match="same channel count, got 12 and 8"):
        blended_rollout(first, other, 0.5, s, TABLEAUX["euler"], 1.0, 1)
    for bad in (-0.1, 1.5, float("nan"), torch.tensor([[0.5, 2.0]])):
        with pytest.raises(ValueError, match=r"\[0, 1\]"):
            check_amount(bad)


def test_the_golden_blend_fixture_is_what_this_code_writes(pair):
    """The cases are BLEND_CASES, each state is the blended rollout of its setting, and each differs
    from both models alone by far more than the engines' tolerance (1e-4), so the fixture would
    catch an engine that ignored the partner or the amount map."""
    first, second, initial = pair
    doc = json.loads((REPO / "tests/fixtures/golden-blend/golden.json").read_text())
    assert torch.equal(_decode(doc["initial"], SHAPE), initial)
    with torch.no_grad():
        torch.testing.assert_close(_decode(doc["field_half"], SHAPE), blended_field(first, second, 0.5, initial), rtol=0, atol=1e-6)
    assert len(doc["cases"]) == len(BLEND_CASES)
    for case, (solver, dt, amount, dx) in zip(doc["cases"], BLEND_CASES):
        a = _decode(case["amount"]["map"], (1, 1, GOLDEN_HEIGHT, GOLDEN_WIDTH)) if isinstance(amount, str) else case["amount"]
        if isinstance(amount, str):
            assert torch.equal(a, blend_amount_map(amount))
        else:
            assert a == amount
        assert (case["solver"], case["dt"], case["steps"], case["dx"], case["dy"]) == (solver, dt, GOLDEN_STEPS, dx, 1.0)
        with torch.no_grad():
            want = blended_rollout(first, second, a, initial, TABLEAUX[solver], dt, GOLDEN_STEPS, dx=dx)
            alone = [m.rollout(initial, TABLEAUX[solver], dt, GOLDEN_STEPS, dx=dx) for m in (first, second)]
        state = _decode(case["state"], SHAPE)
        torch.testing.assert_close(state, want, rtol=0, atol=1e-6)
        if amount == 1.0:  # the partner alone
            torch.testing.assert_close(state, alone[1].contiguous(), rtol=0, atol=1e-6)
        else:
            assert min((state - m).abs().max() for m in alone) > 0.1, case
