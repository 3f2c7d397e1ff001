"""rosbridge's ``png`` compression: a message's JSON text carried as the pixels of a PNG image.

As the rosbridge v2 protocol describes it (and roslibjs decodes it): the UTF-8 bytes of the JSON text fill an
8-bit RGB image row by row, about square (width ⌊√(n/3)⌋), the last pixels padded with ``\\n`` (whitespace, so
the text still parses); the PNG file goes base64-encoded as the ``data`` of a ``png`` op. The image is written
here with ``zlib`` (PNG is a signature and three chunks), so no imaging library is needed.
"""

from __future__ import annotations

import base64
import math
import struct
import zlib

SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _chunk(tag: bytes, body: bytes) -> bytes:
    return struct.pack(">I", len(body)) + tag + body + struct.pack(">I", zlib.crc32(tag + body) & 0xFFFFFFFF)


def png_bytes(text: str) -> bytes:
    """The PNG image whose RGB pixels, row by row, are ``text``'s UTF-8 bytes (padded with newlines)."""
    data = text.encode("utf-8")
    width = max(1, math.floor(math.sqrt(len(data) / 3.0)))
    height = max(1, math.ceil(len(data) / 3.0 / width))
    row = 3 * width
    data += b"\n" * (row * height - len(data))
    scanlines = b"".join(b"\x00" + data[r * row:(r + 1) * row] for r in range(height))  # filter 0: none
    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)  # 8-bit RGB, no interlace
    return SIGNATURE + _chunk(b"IHDR", header) + _chunk(b"IDAT", zlib.compress(scanlines, 9)) + _chunk(b"IEND", b"")


def png_data(text: str) -> str:
    """The ``data`` field of a ``png`` op carrying ``text``: the PNG image, base64-encoded."""
    return base64.b64encode(png_bytes(text)).decode("ascii")
