"""``hdhils export-fmu``: hdhils's own reference ECU as an FMU (FMI 2.0 co-simulation, built with
pythonfmu), so that the FMU path has an ECU FMU to be tested with and hdhils's ECU runs in other
FMI tools (with hdhils installed in the Python they run it with)."""
from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

from hdhils import __version__
from hdhils.fmi import need_fmi_extra

SLAVE = Path(__file__).with_name("slave_ecu.py")
MODEL_IDENTIFIER = "HdhilsReferenceEcu"


INPUT_SUFFIX = "_in"  # an input whose port is also an output (the gear, shift_p) is named so: FMI names are unique


def ecu_ports(model: str) -> tuple[list[str], list[str]]:
    """(inputs, outputs) of the ECU FMU, by port: those of the default interface (hdhils.hil.defaults)."""
    from hdhils.hil.interface import default_interface

    interface = default_interface(model)
    return [b.port for b in interface.to_ecu], [b.port for b in interface.from_ecu]


def input_variable(port: str, outputs) -> str:
    """The FMU variable of an input port: its name, or with :data:`INPUT_SUFFIX` if it is an output too."""
    return port + INPUT_SUFFIX if port in outputs else port


def export_ecu_fmu(ps, out: Path, frame_s: float = 0.01) -> bytes:
    """The FMU of ``ps``'s reference ECU stepping every ``frame_s``, as the bytes of the file."""
    need_fmi_extra("pythonfmu")
    from pythonfmu.builder import FmuBuilder

    from hdhils.params import dumps_toml

    inputs, outputs = ecu_ports(ps.model)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "vehicle.toml").write_text(dumps_toml(ps), encoding="utf-8")
        inputs = {input_variable(port, outputs): port for port in inputs}
        (tmp / "hdhils_ecu.json").write_text(json.dumps({"model": ps.model, "frame_s": frame_s, "inputs": inputs,
                                                         "outputs": outputs, "hdhils_version": __version__,
                                                         "parameters_sha256": ps.sha256()}), encoding="utf-8")
        script = tmp / SLAVE.name
        shutil.copy(SLAVE, script)
        built = FmuBuilder.build_FMU(script, dest=tmp / "dist",
                                     project_files=[tmp / "vehicle.toml", tmp / "hdhils_ecu.json"])
        return with_initial_unknowns(Path(built).read_bytes())


def with_initial_unknowns(fmu: bytes) -> bytes:
    """The FMU with its outputs listed as ``ModelStructure/InitialUnknowns`` too, as FMI 2.0 asks
    of outputs calculated in initialization (pythonfmu 0.7 lists them under ``Outputs`` only, and
    ``fmpy validate`` refuses that)."""
    import io
    import re
    import zipfile

    source = zipfile.ZipFile(io.BytesIO(fmu))
    xml = source.read("modelDescription.xml").decode("utf-8")
    if "<InitialUnknowns>" not in xml:
        outputs = re.search(r"<Outputs>(.*?)</Outputs>", xml, re.S)
        if outputs is not None:
            xml = xml.replace("</Outputs>", f"</Outputs>\n\t\t<InitialUnknowns>{outputs.group(1)}</InitialUnknowns>", 1)
    sink = io.BytesIO()
    with zipfile.ZipFile(sink, "w", zipfile.ZIP_DEFLATED) as out:
        for item in source.infolist():
            data = xml.encode("utf-8") if item.filename == "modelDescription.xml" else source.read(item.filename)
            out.writestr(item, data)
    return sink.getvalue()
