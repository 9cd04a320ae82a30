"""Results that are a pure function of their inputs and of the code that computes them,
kept on disk between node starts (a class's drawn sets, a plant's loop margins).

The directory is ``$TAIL_ILC_CACHE``, else ``$XDG_CACHE_HOME/tail_ilc``, else
``~/.cache/tail_ilc``. A file is named by a sha256 of the inputs and the code
(``cache_key``), so a changed input or a changed source file never reads an old result.
A file that cannot be read or written is ignored (the result is computed); nothing else
depends on the cache.
"""
from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any


def cache_dir() -> Path:
    root = os.environ.get("TAIL_ILC_CACHE")
    if root:
        return Path(root)
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "tail_ilc"


def cache_key(inputs: Any, code: list[Path]) -> str:
    """sha256 of the inputs (as sorted JSON) and of the bytes of each source file."""
    digest = hashlib.sha256(json.dumps(inputs, sort_keys=True, default=str).encode())
    for path in code:
        digest.update(Path(path).read_bytes())
    return digest.hexdigest()


def read_cached(name: str) -> Any | None:
    """The JSON value cached as ``name``, or None (none cached, or unreadable)."""
    try:
        return json.loads((cache_dir() / name).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def write_cached(name: str, value: Any) -> None:
    """Cache ``value`` as ``name`` (whole, by a rename); failures are ignored."""
    directory = cache_dir()
    try:
        directory.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile("w", dir=directory, suffix=".tmp", delete=False,
                                         encoding="utf-8") as stream:
            json.dump(value, stream)
        os.replace(stream.name, directory / name)
    except OSError:
        pass
