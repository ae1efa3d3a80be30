"""hdhils: the Japanese heavy-duty HEV HILS certification procedure (Kokujikan No. 281, 2007)."""
from hdhils import _numba_cache

__version__ = "0.1.0"

_numba_cache.configure()
