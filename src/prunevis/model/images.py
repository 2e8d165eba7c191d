"""Safe image reading: a clear error for missing, broken or gigapixel files, never a decompression bomb."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import TreeFormatError

MAX_IMAGE_PIXELS = 64_000_000  # 8000 x 8000: far beyond any depth camera or photo a tree directory holds
MAX_IMAGE_BYTES = 512 * 1024 * 1024


def read_image(path: Path, max_pixels: int = MAX_IMAGE_PIXELS) -> np.ndarray:
    """Pixels of an image file as an array ((h, w) or (h, w, c); uint8 or uint16 as stored).

    The header is checked before any pixel is decoded: more than ``max_pixels`` pixels is refused.
    """
    from PIL import Image, UnidentifiedImageError

    path = Path(path)
    if not path.is_file():
        raise TreeFormatError(path, "image is missing" if not path.exists() else "expected an image file")
    if path.stat().st_size > MAX_IMAGE_BYTES:
        raise TreeFormatError(path, "image file is too large")
    try:
        with Image.open(path) as img:
            w, h = img.size
            if w * h > max_pixels or w <= 0 or h <= 0:
                raise TreeFormatError(path, f"image of {w}x{h} pixels is refused (limit {max_pixels} pixels)")
            img.load()
            return np.asarray(img)
    except TreeFormatError:
        raise
    except Image.DecompressionBombError:
        raise TreeFormatError(path, f"image is refused: more than {max_pixels} pixels") from None
    except (UnidentifiedImageError, SyntaxError, OSError, ValueError, EOFError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise TreeFormatError(path, f"not a readable image ({reason})") from None
