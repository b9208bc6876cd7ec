"""Writing figures: every figure as PNG and PDF, byte-reproducible.

Lives at the bottom layer so that ``stability``, ``simulate`` and the scripts in
``figures/`` all save the same way.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["save_figure", "save_png_and_pdf"]


def save_png_and_pdf(fig, path: str | Path, *, dpi: int = 150) -> list[Path]:
    """Save ``fig`` at ``path`` and beside it in the other format; close it.

    ``path`` may end in ``.png`` or ``.pdf``.  The PDF carries no creation date,
    so regenerating an unchanged figure changes no byte.
    """
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    other = path.with_suffix(".pdf" if path.suffix.lower() != ".pdf" else ".png")
    written = []
    for target in (path, other):
        meta = {"CreationDate": None} if target.suffix.lower() == ".pdf" else {}
        fig.savefig(target, dpi=dpi, metadata=meta)
        written.append(target)
    plt.close(fig)
    return written


def save_figure(fig, path: str | Path, *, dpi: int = 120) -> Path:
    """Save ``fig`` at ``path`` alone (any format matplotlib knows); close it.

    For the pictures of a command's ``--plot``/``-o``: one file, as asked.

    Raises
    ------
    ValueError
        If the format is unknown or the file cannot be written; the message
        names the file.
    """
    import matplotlib.pyplot as plt

    path = Path(path)
    try:
        formats = fig.canvas.get_supported_filetypes()
        suffix = path.suffix.lower().lstrip(".")
        if suffix not in formats:
            raise ValueError(
                f"{str(path)!r}: unknown picture format {path.suffix or '(none)'!r};"
                f" use one of .{', .'.join(sorted(formats))}"
            )
        meta = {"CreationDate": None} if suffix == "pdf" else {}
        try:
            fig.savefig(path, dpi=dpi, metadata=meta)
        except OSError as exc:
            raise ValueError(f"cannot write {str(path)!r}: {exc.strerror or exc}") from None
    finally:
        plt.close(fig)
    return path
