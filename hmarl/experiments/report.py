"""What the experiments' reports share: a gain as the tables write it."""

from __future__ import annotations

from typing import Any


def gain_text(gain: dict[str, Any] | None) -> str:
    """`+12.3 % (+4.5 to +20.1)`: a `paired_gain` with its interval, or without one for a single seed."""
    if gain is None:
        return ""
    if gain["interval"] is None:
        return f"{gain['value']:+.1f} %"
    low, high = gain["interval"]
    return f"{gain['value']:+.1f} % ({low:+.1f} to {high:+.1f})"
