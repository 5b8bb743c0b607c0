"""Self-contained HTML: the figure with plotly.js embedded (opens offline, in any browser)."""

from __future__ import annotations

from pathlib import Path

from ..records import atomic_write_bytes

__all__ = ["write_html"]


def write_html(fig, path) -> Path:
    """Write ``fig`` to ``path`` with plotly.js inline (no CDN, no network) and return the path."""
    html = fig.to_html(include_plotlyjs=True, full_html=True, config={"displaylogo": False, "responsive": True})
    return atomic_write_bytes(Path(path), html.encode("utf-8"))
