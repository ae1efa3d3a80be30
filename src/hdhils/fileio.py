"""Reading input text, and writing output files so that a failure never leaves a half-written one behind."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

from hdhils.errors import HdhilsError


def read_text(path: Path | str, expected: str = "a text file") -> str:
    """A UTF-8 text file (a byte-order mark allowed), or a clear error: a binary file or another
    encoding is named with the offending byte's line."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise HdhilsError(f"{path}: cannot read ({e.strerror})") from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        kind = "binary data" if b"\0" in data[:4096] else f"byte 0x{data[e.start]:02x}, not UTF-8"
        raise HdhilsError(f"{path}:{line}: expected {expected} in UTF-8, found {kind}") from None


# the paths the command being run was given, resolved, each with the options that gave it (note_given)
_GIVEN: dict[Path, list[str]] = {}


def note_given(options: dict[str, object]) -> None:
    """The command's options (name as the user writes it -> value), whose paths
    :func:`check_outputs` compares: an input is never an output, nor one output another."""
    _GIVEN.clear()
    for name, value in options.items():
        for v in value if isinstance(value, (list, tuple)) else [value]:
            if isinstance(v, (str, os.PathLike)) and str(v):
                _GIVEN.setdefault(Path(v).resolve(), []).append(name)


def check_outputs(files=(), folders=(), reports=()) -> None:
    """Refuse, before any work, outputs that could not be written. The one rule for every command:
    an output file's folder must exist and take a new file (and the file must not be a folder); an
    output folder (a report, ``params export-m``'s) may be new, one level deep: its parent must
    exist, and it must not be a file; no output is a path the command was given for anything else
    (:func:`note_given`: an input, another output). A report's folder (``reports``) is also new,
    empty or an earlier hdhils report (:func:`_check_report_folder`). ``None`` entries (options not
    given) are skipped."""
    for path in (Path(f) for f in reports if f is not None):
        _check_report_folder(path)
    folders = [*folders, *reports]
    for path in (Path(f) for f in files if f is not None):
        _not_given_twice(path)
        if path.is_dir():
            raise HdhilsError(f"{path}: is a folder; expected the name of an output file")
        if not path.parent.is_dir():
            raise HdhilsError(f"{path}: the folder {path.parent} does not exist")
        _writable(path.parent, path)
    for path in (Path(f) for f in folders if f is not None):
        _not_given_twice(path)
        if path.exists() and not path.is_dir():
            raise HdhilsError(f"{path}: is a file; expected an output folder (new or existing)")
        if not path.parent.is_dir():
            raise HdhilsError(f"{path}: the folder {path.parent} does not exist (an output folder is made one "
                              "level deep)")
        _writable(path if path.is_dir() else path.parent, path)


# what a report folder holds (hdhils.report.html.render; runs/: the logs of runs on the HILS loop)
REPORT_ENTRIES = ("index.html", "manifest.json", "runs")


def _check_report_folder(folder: Path) -> None:
    """A report is written into a new or empty folder, or over an earlier hdhils report (its
    index.html and manifest.json, which :func:`earlier_report` names): never into a folder of other
    files, whose own index.html would be lost, nor over a file the command reads."""
    if not folder.is_dir():
        return
    others = sorted(e.name for e in folder.iterdir() if e.name not in REPORT_ENTRIES)
    manifest = folder / "manifest.json"
    if not others and manifest.is_file() and _manifest(manifest).get("tool") != "hdhils":
        others = ["manifest.json (not hdhils's)"]
    if others:
        shown = ", ".join(others[:3]) + (f" and {len(others) - 3} more" if len(others) > 3 else "")
        raise HdhilsError(f"{folder}: holds files that are not an hdhils report ({shown}); give a new or empty "
                          "folder for the report (index.html, manifest.json and, of runs on the HILS loop, runs/)")
    for name in REPORT_ENTRIES[:2]:
        given = _GIVEN.get((folder / name).resolve())
        if given:
            raise HdhilsError(f"{folder / name}: given as {given[0]}; the report in {folder} would be written over it "
                              "(give another folder for the report)")


def _manifest(path: Path) -> dict:
    """A report's manifest.json, {} if it is no JSON object."""
    import json

    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return doc if isinstance(doc, dict) else {}


def earlier_report(folder) -> str | None:
    """The note that a report replaces the one made in ``folder`` before (with what made it), or
    None: taken before the new one is written."""
    manifest = Path(folder) / "manifest.json" if folder else None
    if manifest is None or not manifest.is_file():
        return None
    made = (_manifest(manifest).get("provenance") or {}).get("command")
    return f"{folder}: the report made there before{f' ({made})' if made else ''} replaced"


def _not_given_twice(path: Path) -> None:
    options = _GIVEN.get(path.resolve(), [])
    if len(options) > 1:
        raise HdhilsError(f"{path}: given as {' and as '.join(options)}; an output must be a path of its own, not "
                          "an input or another output")


def _writable(folder: Path, output: Path) -> None:
    """A file can be made in ``folder`` (tried: permissions, a read-only file system, the user's rights)."""
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as e:
        raise HdhilsError(f"{output}: cannot write in {folder} ({e.strerror})") from None


def write_files_atomically(files: dict[Path, str | bytes], folders=()) -> None:
    """Write every file (text, or bytes as they are) to a temporary beside it, then move all into
    place with the permissions a new file gets (the umask's, not the temporary's 0600).

    ``folders`` (output folders, :func:`check_outputs`) are made if missing. Nothing is written
    unless every temporary was written, and a folder made for a write that failed is removed; a
    file that exists is replaced.
    """
    check_outputs((), folders)
    staged: list[tuple[str, Path]] = []
    made: list[Path] = []
    umask = os.umask(0)
    os.umask(umask)
    try:
        for folder in (Path(f) for f in folders if f is not None):
            if not folder.is_dir():
                folder.mkdir()
                made.append(folder)
        for path, content in files.items():
            path = Path(path)
            check_outputs([path])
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
        made.clear()
    except OSError as e:
        raise HdhilsError(f"{e.filename or 'output'}: cannot write ({e.strerror})") from None
    finally:
        for tmp, _ in staged:
            if os.path.exists(tmp):
                os.unlink(tmp)
        for folder in reversed(made):
            folder.rmdir()
