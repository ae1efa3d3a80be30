"""Writing output files so that a failure never leaves a half-written one behind."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

from hdhils.errors import HdhilsError


def write_files_atomically(files: dict[Path, str | bytes]) -> None:
    """Write every file (text, or bytes as they are) to a temporary beside it, then move all into
    place with the permissions a new file gets (the umask's, not the temporary's 0600).

    Nothing is written unless every temporary was written; a file that exists is replaced.
    """
    staged: list[tuple[str, Path]] = []
    umask = os.umask(0)
    os.umask(umask)
    try:
        for path, content in files.items():
            path = Path(path)
            if not path.parent.is_dir():
                raise HdhilsError(f"{path}: the folder {path.parent} does not exist")
            fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
            staged.append((tmp, path))
            if isinstance(content, bytes):
                with os.fdopen(fd, "wb") as f:
                    f.write(content)
            else:
                with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
                    f.write(content)
            os.chmod(tmp, 0o666 & ~umask)
        for tmp, path in staged:
            os.replace(tmp, path)
        staged.clear()
    except OSError as e:
        raise HdhilsError(f"{e.filename or 'output'}: cannot write ({e.strerror})") from None
    finally:
        for tmp, _ in staged:
            if os.path.exists(tmp):
                os.unlink(tmp)
