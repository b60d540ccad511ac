"""Figure helpers shared by every result writer: headless pyplot and one way to save (atomic)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from exostab.atomic_io import save_figure_atomic


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the Agg backend (figures are files; no display is needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(figure: Any, path: str | Path, dpi: int = 130) -> Path:
    """Lay out ``figure``, write it to ``path`` as PNG at ``dpi`` (atomically) and close it;
    returns the path."""
    import matplotlib.pyplot as plt

    try:
        figure.tight_layout()
        return save_figure_atomic(figure, path, dpi=dpi)
    finally:
        plt.close(figure)
