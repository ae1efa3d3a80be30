"""Models and ECUs as FMUs (FMI 2.0 and 3.0 co-simulation): an ECU FMU in place of the reference ECU model,
bound to the Table 2 / 3 ports as a CAN ECU is (:mod:`hdhils.fmi.ecu`), a plant FMU in place of
hdhils's HEV model (:mod:`hdhils.fmi.plant`), and hdhils's own reference ECU and plant exported as
FMUs (:mod:`hdhils.fmi.export`). FMUs are loaded with FMPy and built with pythonfmu or
pythonfmu3: ``pip install 'hdhils[fmi]'``. docs/fmi.md."""
from __future__ import annotations

from hdhils.errors import HdhilsError


def need_fmi_extra(*modules: str) -> None:
    """FMPy (and pythonfmu or pythonfmu3 to build), or the error that says how to install them."""
    from importlib.util import find_spec

    names = {"fmpy": "FMPy", "pythonfmu": "pythonfmu", "pythonfmu3": "pythonfmu3"}
    missing = [names[m] for m in modules if find_spec(m) is None]
    if missing:
        raise HdhilsError(f"FMUs need {', '.join(missing)}: python -m pip install 'hdhils[fmi]'")


def binding_document(path, model: str) -> dict:
    """A binding file's TOML (docs/fmi.md), its ``model`` the vehicle's, or the error naming the file."""
    import tomllib

    from hdhils.fileio import read_text

    try:
        doc = tomllib.loads(read_text(path, "TOML"))
    except tomllib.TOMLDecodeError as e:
        raise HdhilsError(f"{path}: expected TOML, {e}") from None
    if doc.get("model") != model:
        raise HdhilsError(f"{path}: model: expected {model!r} (the vehicle's), found {doc.get('model')!r}")
    return doc
