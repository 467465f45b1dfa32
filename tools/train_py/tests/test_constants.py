"""tests/fixtures/constants.json is the contract both test suites check their definitions against:
the committed file must be what nca-fixtures writes now, and the limits it states must be what the
model reader enforces."""

from __future__ import annotations

import json

import pytest

from nca_lab.fixtures import constants, golden_model
from nca_lab.model_format import ModelFormatError, load_model_document, model_document

from conftest import REPO

FILE = REPO / "tests" / "fixtures" / "constants.json"


def test_committed_constants_are_current():
    # json round trip: tuples become lists, as in the file.
    assert json.loads(FILE.read_text()) == json.loads(json.dumps(constants()))


def test_stencils_and_splits_agree():
    c = json.loads(FILE.read_text())
    lap = c["stencils"]["laplacian"]
    for split in c["laplacian_splits"].values():
        lx, ly = split["lap_x"], split["lap_y"]
        assert ly == [list(r) for r in zip(*lx)]  # lap_y = lap_x transposed
        assert [[a + b for a, b in zip(ra, rb)] for ra, rb in zip(lx, ly)] == lap


@pytest.mark.parametrize("field", ["channels", "hidden"])
def test_model_reader_enforces_the_stated_limits(field):
    lo, hi = json.loads(FILE.read_text())["model_limits"][field]
    doc = model_document(golden_model(), "limits", {"source": "test"})
    for bad in (lo - 1, hi + 1):
        with pytest.raises(ModelFormatError, match=f"{field} must be in \\[{lo}, {hi}\\]"):
            load_model_document({**doc, field: bad})


def test_model_reader_enforces_the_noise_level_limits():
    lo, hi = json.loads(FILE.read_text())["model_limits"]["noise_level"]  # (lo, hi]
    doc = model_document(golden_model(), "limits", {"source": "test"})
    for bad in (lo, hi + 1):
        with pytest.raises(ModelFormatError, match="noise_level must be in"):
            load_model_document({**doc, "noise_level": bad})
    assert load_model_document({**doc, "noise_level": hi})[0].config.noise_level == hi
