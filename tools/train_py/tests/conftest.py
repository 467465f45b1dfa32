from __future__ import annotations

from pathlib import Path

import pytest
import torch

from nca_lab.threads import configure_threads

REPO = Path(__file__).resolve().parents[3]
TEXTURES = REPO.parent / "shared" / "textures"

configure_threads()


@pytest.fixture(scope="session")
def textures_dir() -> Path:
    assert TEXTURES.is_dir(), f"{TEXTURES} missing: ../shared/textures must sit beside the checkout"
    return TEXTURES


@pytest.fixture(scope="session")
def vgg():
    from nca_lab.vgg import VGGFeatures

    return VGGFeatures()


def active_model(seed: int = 0, scale: float = 0.02):
    """A NoiseNCA with small random non-zero W2 (the trained init is zero, which does nothing)."""
    from nca_lab.model import NoiseNCA

    torch.manual_seed(seed)
    m = NoiseNCA()
    with torch.no_grad():
        m.w2.weight.normal_(0.0, scale)
        m.w1.bias.normal_(0.0, 0.05)
    return m
