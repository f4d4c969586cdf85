"""Figures that never overwrite a user's file.

A PNG written by :func:`save_figure` carries a text chunk ``hexafly-pixels``
with the SHA-256 of its decoded pixels. A later :func:`save_figure` to the
same path replaces the file only when it still carries that tag and its
pixels still match it: a file of the user's, or a figure edited since, is
refused (``FileExistsError``) and left as it was.
"""

from __future__ import annotations

import hashlib
import io
import os
import tempfile
from typing import Any, Union

TAG = "hexafly-pixels"
PathLike = Union[str, "os.PathLike[str]"]


def _pixels_digest(img: Any) -> str:
    h = hashlib.sha256()
    h.update(f"{img.mode} {img.size[0]}x{img.size[1]}\n".encode())
    h.update(img.tobytes())
    return h.hexdigest()


def _ours(path: str) -> bool:
    try:
        from PIL import Image
    except ImportError:  # pragma: no cover - matplotlib brings pillow
        return False
    try:
        with Image.open(path) as img:
            if img.format != "PNG":
                return False
            tag = img.text.get(TAG) if hasattr(img, "text") else None
            return tag is not None and tag == _pixels_digest(img)
    except Exception:  # not an image, damaged, unreadable: not ours
        return False


def check_figure_path(path: PathLike) -> None:
    """Raise ``FileExistsError`` (or ``ValueError``) when :func:`save_figure`
    would refuse ``path``: it exists and is not a figure hexafly wrote there
    unchanged, or its folder does not exist. Call it before long work."""
    p = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(p))
    if not os.path.isdir(folder):
        raise ValueError(f"{p}: the folder {folder} does not exist")
    if os.path.lexists(p):
        if os.path.islink(p) or not os.path.isfile(p) or not _ours(p):
            raise FileExistsError(
                f"{p}: exists and is not a figure hexafly wrote (or it was changed since); "
                "choose another name, nothing was written"
            )


def save_figure(fig: Any, path: PathLike, dpi: int = 100) -> None:
    """Save a matplotlib figure as PNG at ``path``, all at once (a temporary
    file beside it is renamed into place), tagged so that a later run may
    replace it; an existing file that is not such a figure is refused."""
    from PIL import Image, PngImagePlugin

    check_figure_path(path)
    p = os.fspath(path)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    buf.seek(0)
    with Image.open(buf) as img:
        img.load()
        info = PngImagePlugin.PngInfo()
        info.add_text(TAG, _pixels_digest(img))
        fd, tmp = tempfile.mkstemp(prefix=".hexafly-figure-", suffix=".png", dir=os.path.dirname(os.path.abspath(p)))
        try:
            with os.fdopen(fd, "wb") as f:
                img.save(f, format="PNG", pnginfo=info)
            os.chmod(tmp, 0o666 & ~_umask())
            check_figure_path(p)
            os.replace(tmp, p)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m
