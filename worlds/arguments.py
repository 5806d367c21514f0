"""Constructor argument checks shared by every world (one message per rule)."""

from __future__ import annotations


def check_common(
    obs: str,
    image_size: int,
    render_mode: str | None,
    slip_prob: float | None = None,
    min_size: int = 8,
    max_size: int | None = None,
) -> None:
    """Raise ``ValueError`` naming the argument unless all of them are valid.

    Args:
        obs: ``"pixels"`` or ``"vector"``.
        image_size: an integer in ``[min_size, max_size]``.
        render_mode: ``"rgb_array"`` or None.
        slip_prob: a probability, when the world has one.
    """
    if obs not in ("pixels", "vector"):
        raise ValueError(f"obs must be 'pixels' or 'vector', got '{obs}'")
    too_big = max_size is not None and isinstance(image_size, int) and image_size > max_size
    if not isinstance(image_size, int) or image_size < min_size or too_big:
        bound = f">= {min_size}" if max_size is None else f"in [{min_size}, {max_size}]"
        raise ValueError(f"image_size must be an integer {bound}, got {image_size!r}")
    if slip_prob is not None and not 0.0 <= slip_prob <= 1.0:
        raise ValueError(f"slip_prob must lie in [0, 1], got {slip_prob}")
    if render_mode not in (None, "rgb_array"):
        raise ValueError(f"render_mode must be 'rgb_array' or None, got '{render_mode}'")
