import hashlib

import torch

from nca_lab.loss import TextureLoss, overflow_loss
from nca_lab import vgg as vgg_module
from nca_lab.vgg import VGGFeatures, convert_from_onnx, load_vgg16_state, onnx_source_path


def test_vgg_weights_are_the_imagenet_ones(tmp_path):
    state = load_vgg16_state(tmp_path)  # converts into an empty cache
    # Known values of the original (Simonyan & Zisserman / Keras) ImageNet VGG16 conv1_1 bias.
    assert torch.allclose(state["0.bias"][:3], torch.tensor([0.73429835, 0.09340367, 0.06775674]))
    assert state["0.weight"].shape == (64, 3, 3, 3) and state["28.weight"].shape == (512, 512, 3, 3)
    cached = list(tmp_path.glob("vgg16_features_*.pt"))
    assert len(cached) == 1
    again = load_vgg16_state(tmp_path)  # now read from the cache
    assert all(torch.equal(state[k], again[k]) for k in state)


def test_vgg_conversion_reads_every_conv():
    state = convert_from_onnx(onnx_source_path())
    assert len(state) == 26


def test_target_is_far_closer_to_itself_than_to_a_shuffle(vgg, textures_dir):
    from nca_lab.images import load_target

    t = load_target(textures_dir / "bubbly_0101.jpg", 64)
    shuffled = t.flatten(2)[:, :, torch.randperm(64 * 64, generator=torch.Generator().manual_seed(0))].view_as(t)
    gen = torch.Generator().manual_seed(0)
    for kind in ("ot", "gram", "sw"):
        loss = TextureLoss(t, kind, vgg=vgg)
        self_loss = loss(t, gen).item()
        shuffled_loss = loss(shuffled, gen).item()
        assert self_loss < 0.1 * shuffled_loss, f"{kind}: {self_loss} vs {shuffled_loss}"
    noise = TextureLoss(t, "ot", vgg=vgg)(torch.rand(2, 3, 64, 64), gen)
    assert noise.shape == (2,) and (1.0 < noise).all() and (noise < 20.0).all(), "normalised features: O(1-10)"


def test_loss_gives_gradients(vgg, textures_dir):
    from nca_lab.images import load_target

    t = load_target(textures_dir / "dotted_0201.jpg", 32)
    x = torch.rand(1, 3, 32, 32, requires_grad=True)
    TextureLoss(t, vgg=vgg)(x).sum().backward()
    assert torch.isfinite(x.grad).all() and x.grad.abs().sum() > 0


def test_overflow_term():
    s = torch.tensor([0.5, -1.0, 1.5, -3.0])
    assert overflow_loss(s).item() == 2.5
    assert overflow_loss(torch.zeros(3)).item() == 0.0


def test_unknown_loss_kind(vgg):
    import pytest

    with pytest.raises(ValueError, match="unknown loss"):
        TextureLoss(torch.rand(1, 3, 32, 32), "l2", vgg=vgg)


def test_vgg_module_is_frozen(vgg):
    assert isinstance(vgg, VGGFeatures) and not any(p.requires_grad for p in vgg.parameters())



def test_a_conversion_during_another_one_leaves_both_intact(tmp_path, monkeypatch):
    """Two training workers started together both find the cache empty and convert. Here the
    second one runs whole between the first's write and its rename (the order that lost a
    worker once): each writes a temporary file of its own, so neither renames the other's away."""
    real_save = torch.save
    calls = []

    def save_then_let_another_convert(obj, path):
        real_save(obj, path)
        calls.append(path)
        if len(calls) == 1:
            load_vgg16_state(tmp_path)

    monkeypatch.setattr(vgg_module.torch, "save", save_then_let_another_convert)
    state = load_vgg16_state(tmp_path)
    assert len(calls) == 2 and calls[0] != calls[1]
    assert [p.name for p in tmp_path.iterdir()] == [f"vgg16_features_{_digest()}.pt"]  # no temporary left
    assert torch.equal(state["0.bias"], load_vgg16_state(tmp_path)["0.bias"])


def _digest() -> str:
    return hashlib.sha256(onnx_source_path().read_bytes()).hexdigest()[:16]
