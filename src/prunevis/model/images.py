"""Images in and out: safe reading (a clear error for missing, broken or gigapixel files, never a decompression
bomb) and the one PNG encoder of the package (8-bit grey, RGB, RGBA; 16-bit grey kept exact, for depth)."""

from __future__ import annotations

import io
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


PNG_KINDS = {(0, "uint8"), (3, "uint8"), (4, "uint8"), (0, "uint16")}  # (channels, 0 for (h, w); dtype)


def encode_png(image: np.ndarray, compress_level: int = 6) -> bytes:
    """PNG bytes of ``image``: (h, w) uint8 grey, (h, w, 3) uint8 RGB, (h, w, 4) uint8 RGBA or (h, w) uint16
    grey (16 bits a sample, e.g. depth in mm: read back bit for bit). ``compress_level`` 0-9 (zlib): 6 is
    PIL's default, lower is faster and larger. Any other shape or dtype is a ValueError, never a silent cast."""
    from PIL import Image

    arr = np.asarray(image)
    channels = 0 if arr.ndim == 2 else arr.shape[-1] if arr.ndim == 3 else -1
    if (channels, arr.dtype.name) not in PNG_KINDS or arr.size == 0:
        raise ValueError(f"cannot write a {arr.dtype} image of shape {arr.shape} as PNG "
                         "(grey, RGB or RGBA uint8, or grey uint16)")
    arr = np.ascontiguousarray(arr, dtype=arr.dtype.newbyteorder("<"))  # PIL's 16-bit grey is little-endian
    buffer = io.BytesIO()
    Image.fromarray(arr).save(buffer, format="PNG", compress_level=compress_level)
    return buffer.getvalue()
