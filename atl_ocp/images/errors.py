"""The error of a photograph that cannot be read as one loop (raised by the reader's steps)."""

from __future__ import annotations

__all__ = ["ImageError"]


class ImageError(ValueError):
    """An image that cannot be read or does not show exactly one loop."""
