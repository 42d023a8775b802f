"""Output paths: one that cannot be written is refused before any work, naming the path and why."""

from __future__ import annotations

import os


def ensure_writable(path: str, folder: bool = False) -> None:
    """Refuse, before any work, an output that cannot be written: ``path`` a file (its folder is made if missing) or,
    with ``folder``, a folder. A file is created there and removed again; an ``OSError`` names ``path`` and why."""
    target = path if folder else (os.path.dirname(os.path.abspath(path)) or ".")
    try:
        os.makedirs(target, exist_ok=True)
        probe = os.path.join(target, f".pewarp_write_test_{os.getpid()}")
        with open(probe, "w"):
            pass
        os.remove(probe)
    except OSError as e:
        raise OSError(f"{path}: cannot write there ({e.strerror or e})") from None
