"""Output paths, checked before a command does any work (nothing is created)."""

import os
from pathlib import Path

from ..errors import InputError


def _nearest_existing(path: Path) -> Path:
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _why_not_writable(path: Path, kind: str) -> str | None:
    """Why ``path`` cannot be written as a ``kind`` ('file' or 'dir'), or None when it can (nothing is created)."""
    if path.is_dir() and kind == "file":
        return "is a folder; give a file name"
    if path.exists() and not path.is_dir() and kind == "dir":
        return "is a file, not a folder"
    if path.exists():
        return None if os.access(path, os.W_OK) else "no write permission"
    base = _nearest_existing(path)
    if not base.is_dir():
        return f"cannot be created: {base} is a file, not a folder"
    if not os.access(base, os.W_OK | os.X_OK):
        return f"cannot be created: no write permission in {base}"
    return None


def check_out(value, flag: str, kind: str) -> None:
    """Raise InputError('--out PATH: why') when an output path cannot be written."""
    path = Path(value).expanduser()
    if kind == "image":
        from matplotlib.backend_bases import FigureCanvasBase

        if not path.is_dir() and path.suffix.lstrip(".").lower() not in FigureCanvasBase.get_supported_filetypes():
            what = f"unknown image type {path.suffix!r}" if path.suffix else "no image extension"
            raise InputError(f"{flag} {value}: {what}; end the name in .png, .pdf, .svg or .jpg")
        kind = "file"
    elif kind == "prefix":  # --checkpoint PATH writes PATH.<rule>.json
        path, kind = Path(f"{path}.moves.json"), "file"
    try:
        why = _why_not_writable(path, kind)
    except OSError as e:  # a name too long, a loop of links...
        why = e.strerror or str(e)
    if why:
        raise InputError(f"{flag} {value}: {why}")


def check_outputs(cmd) -> None:
    """Check every output path a command declared before it does any work."""
    for name, kind in cmd.OUTPUTS.items():
        value = getattr(cmd, name, None)
        if value:
            check_out(value, "--" + name.replace("_", "-"), kind)


def refuse_existing(path, flag: str = "--out") -> None:
    if Path(path).exists():
        raise InputError(f"{flag} {path} exists; choose another path or delete it first (nothing is overwritten)")
