"""Where numba keeps the compiled kernels.

numba's on-disk cache (``cache=True``) is invalidated by the time stamp of the file that defines
the cached function, not of the functions it inlines from other modules (``hdhils.maps``,
``hdhils.plant.*``). A change there would silently reuse stale machine code. So the cache lives
in a folder named by a hash of every source file of the package: any change to any module
gives a fresh folder. ``NUMBA_CACHE_DIR``, if the user sets it, is respected as it is.
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path


def source_hash() -> str:
    root = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def configure() -> None:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "hdhils" / "numba" / source_hash()
    os.environ["NUMBA_CACHE_DIR"] = str(base)
    import sys

    if "numba" in sys.modules:  # numba was imported first: its config already read the environment
        from numba.core import config

        config.CACHE_DIR = str(base)
