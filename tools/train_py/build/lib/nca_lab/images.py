"""Loading target images with errors that say what is wrong."""

from __future__ import annotations

import io
import warnings
from pathlib import Path

import numpy as np
import torch
from PIL import Image, UnidentifiedImageError

from .atomic_file import write_atomic

MIN_SIDE = 16  # below this the deepest VGG layer (1/16 resolution) has no pixels left
# The largest image read: 4096 x 4096 pixels (64 MB as RGB), checked from the file's header before
# anything is decoded, so a small file claiming a huge size is refused at no cost.
MAX_PIXELS = 4096 * 4096


class ImageError(ValueError):
    pass


def load_target(path: str | Path, max_size: int = 128) -> torch.Tensor:
    """An RGB image as [1, 3, H, W] in [0, 1], resized so its longer side is at most max_size."""
    p = Path(path)
    if not p.is_file():
        raise ImageError(f"target image {p} does not exist or is not a file")
    too_big = f"more than {MAX_PIXELS} pixels (4096 x 4096); resize it first"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)  # our own cap, below, is lower
            im = Image.open(p)  # reads the header only
        with im:
            w, h = im.size
            if w * h > MAX_PIXELS:
                raise ImageError(f"target image {p} is {w}x{h}, {too_big}")
            im.load()
            img = im.convert("RGB")
    except Image.DecompressionBombError:  # Pillow's own check in open(), at a far larger size
        raise ImageError(f"target image {p} claims {too_big}") from None
    except (UnidentifiedImageError, OSError, SyntaxError) as e:
        raise ImageError(f"target image {p} could not be read as an image: {e}") from None
    if min(img.size) < MIN_SIDE:
        raise ImageError(f"target image {p} is {img.size[0]}x{img.size[1]}; each side must be at least {MIN_SIDE} px")
    scale = max_size / max(img.size)
    if scale < 1.0:
        img = img.resize((max(MIN_SIDE, round(img.size[0] * scale)), max(MIN_SIDE, round(img.size[1] * scale))), Image.LANCZOS)
    arr = np.asarray(img, dtype=np.float32) / 255.0
    return torch.from_numpy(arr).permute(2, 0, 1).unsqueeze(0).contiguous()


def same_image_file(a: str | Path, b: str | Path) -> bool:
    """The same path, or two files with the same bytes: a texture moved (say, into the
    repository's data/textures) is the same target, so a resume or a study's job reuses its run."""
    if Path(a) == Path(b):
        return True
    try:
        return Path(a).read_bytes() == Path(b).read_bytes()
    except OSError:
        return False


def png_bytes(rgb: torch.Tensor) -> bytes:
    """[3, H, W] (or [1, 3, H, W]) in [0, 1] as PNG bytes (the exporter checks their size before writing)."""
    arr = rgb.detach().reshape(3, *rgb.shape[-2:]).clamp(0, 1).permute(1, 2, 0).cpu().numpy()
    out = io.BytesIO()
    Image.fromarray((arr * 255.0 + 0.5).astype(np.uint8)).save(out, format="PNG")
    return out.getvalue()


def save_rgb(rgb: torch.Tensor, path: str | Path) -> None:
    """Save [3, H, W] (or [1, 3, H, W]) in [0, 1] as a PNG."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    write_atomic(Path(path), png_bytes(rgb))
