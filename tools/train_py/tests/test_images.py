import pytest
from PIL import Image

from nca_lab.images import ImageError, load_target


def test_loads_and_resizes(textures_dir):
    t = load_target(textures_dir / "bubbly_0101.jpg", 64)
    assert t.shape == (1, 3, 64, 64) and 0.0 <= t.min() and t.max() <= 1.0


def test_missing_image(tmp_path):
    with pytest.raises(ImageError, match="does not exist"):
        load_target(tmp_path / "nope.png")


def test_corrupt_image(tmp_path):
    bad = tmp_path / "bad.jpg"
    bad.write_bytes(b"\xff\xd8\xff not really a jpeg")
    with pytest.raises(ImageError, match="could not be read"):
        load_target(bad)


def test_too_small_image(tmp_path):
    small = tmp_path / "small.png"
    Image.new("RGB", (8, 40)).save(small)
    with pytest.raises(ImageError, match="at least 16"):
        load_target(small)


def test_grayscale_and_rgba_become_rgb(tmp_path):
    for mode in ("L", "RGBA"):
        p = tmp_path / f"{mode}.png"
        Image.new(mode, (32, 20)).save(p)
        assert load_target(p).shape == (1, 3, 20, 32)
