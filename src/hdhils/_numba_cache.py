"""Where numba keeps the compiled kernels, keyed by the package's content.

numba's own locators name a function's cache folder by the path of its source file, and (before
numba 0.60) stamp it with the file's modification time: a new virtual environment or a reinstall
of the same sources compiled everything again. Nor does numba's stamp cover the functions a
kernel inlines from other modules (``hdhils.maps``, ``hdhils.plant.*``): a change there would
silently reuse stale machine code.

So hdhils's functions are cached by :class:`ContentLocator`: in a folder named by a hash of every
source file of the package, stamped with that hash, under the file's path inside the package.
The same sources find the same compiled code wherever they are installed; any change to any
module gives a fresh folder. numba keys each entry further by the signature and the processor
(its "magic tuple"), so one cache folder may serve machines of several kinds.

The folder: ``$HDHILS_CACHE_DIR`` if set, else ``$NUMBA_CACHE_DIR/hdhils`` if the user set numba's,
else ``$XDG_CACHE_HOME/hdhils/numba`` (``~/.cache/hdhils/numba``).
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

PACKAGE_ROOT = Path(__file__).resolve().parent


def source_hash() -> str:
    digest = hashlib.sha256()
    for path in sorted(PACKAGE_ROOT.rglob("*.py")):
        digest.update(str(path.relative_to(PACKAGE_ROOT)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_root() -> Path:
    if os.environ.get("HDHILS_CACHE_DIR"):
        return Path(os.environ["HDHILS_CACHE_DIR"])
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"]) / "hdhils"
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "hdhils" / "numba"


def configure() -> None:
    """Put :class:`ContentLocator` first among numba's cache locators and register the compile
    announcer (numba is imported here; :mod:`hdhils.kernel` calls it once, before any decorator)."""
    from numba.core import caching

    stamp = source_hash()
    folder = cache_root() / stamp

    class ContentLocator(caching._CacheLocator):
        """The cache of a function of this package: ``folder / <its module's folder>``."""

        def __init__(self, py_func, py_file):
            self._lineno = py_func.__code__.co_firstlineno
            self._path = folder / Path(py_file).resolve().relative_to(PACKAGE_ROOT).parent

        def get_cache_path(self):
            return str(self._path)

        def get_source_stamp(self):
            return stamp

        def get_disambiguator(self):
            return str(self._lineno)

        @classmethod
        def from_function(cls, py_func, py_file):
            if not Path(py_file).resolve().is_relative_to(PACKAGE_ROOT):
                return None
            self = cls(py_func, py_file)
            try:
                self.ensure_cache_path()
            except OSError:  # not writable: numba's other locators, or no cache
                return None
            return self

    locators = caching.CacheImpl._locator_classes
    locators[:] = [c for c in locators if c.__name__ != "ContentLocator"]
    locators.insert(0, ContentLocator)
    _register_announcer()


COMPILING = ("compiling the simulation kernel (first run of this version on this machine only; "
             "about 35 s for each model on two cores, a few seconds for the fuel map's look-ups)")


def announce_compiles(say) -> None:
    """Call ``say(COMPILING)`` when numba starts its first compile after this call (a kernel
    loaded from the cache is no compile). numba is not imported here: the listener is registered
    by :func:`configure`, when the first compiled module is imported."""
    _announcer.update(say=say, said=False)


_announcer = {"say": None, "said": False}


def _register_announcer() -> None:
    from numba.core import event

    class Announce(event.Listener):
        def on_start(self, ev):
            if _announcer["say"] is not None and not _announcer["said"]:
                _announcer["said"] = True
                _announcer["say"](COMPILING)

        def on_end(self, ev):
            pass

    event.register("numba:compile", Announce())
