"""``hdhils export-fmu``: hdhils's own reference ECU (``--part ecu``) or HEV model (``--part plant``)
as an FMU (FMI 2.0 or 3.0 co-simulation, built with pythonfmu or pythonfmu3), so that the FMU path has FMUs to be tested
with and hdhils's ECU and model run in other FMI tools (with hdhils installed in the Python they
run it with)."""
from __future__ import annotations

import json
import tempfile
from pathlib import Path

from hdhils import __version__
from hdhils.fmi import need_fmi_extra

SLAVE = Path(__file__).with_name("slave_ecu.py")
PLANT_SLAVE = Path(__file__).with_name("slave_plant.py")


INPUT_SUFFIX = "_in"  # an input whose port is also an output (the gear, shift_p) is named so: FMI names are unique


def ecu_ports(model: str) -> tuple[list[str], list[str]]:
    """(inputs, outputs) of the ECU FMU, by port: those of the default interface (hdhils.hil.defaults)."""
    from hdhils.hil.interface import default_interface

    interface = default_interface(model)
    return [b.port for b in interface.to_ecu], [b.port for b in interface.from_ecu]


def input_variable(port: str, outputs) -> str:
    """The FMU variable of an input port: its name, or with :data:`INPUT_SUFFIX` if it is an output too."""
    return port + INPUT_SUFFIX if port in outputs else port


def export_ecu_fmu(ps, out: Path, frame_s: float = 0.01, fmi: int = 2) -> bytes:
    """The FMU (FMI ``fmi``.0) of ``ps``'s reference ECU stepping every ``frame_s``, as the bytes of
    the file."""
    inputs, outputs = ecu_ports(ps.model)
    return _build(ps, SLAVE, fmi, "hdhils_ecu.json", {"model": ps.model, "frame_s": frame_s,
                                                 "inputs": {input_variable(port, outputs): port for port in inputs},
                                                 "outputs": outputs})


def export_plant_fmu(ps, out: Path, frame_s: float = 0.01, fmi: int = 2) -> bytes:
    """The FMU (FMI ``fmi``.0) of ``ps``'s HEV model for approval (:mod:`hdhils.sim.frame_plant`)
    stepping every ``frame_s``, its parameter ``initial_soc_pct`` starting at the vehicle's initial
    SOC."""
    from hdhils.plant.driveline import initial_soc_pct
    from hdhils.sim.frame_plant import plant_ports

    inputs, outputs = plant_ports(ps.model)
    return _build(ps, PLANT_SLAVE, fmi, "hdhils_plant.json", {
        "model": ps.model, "frame_s": frame_s, "initial_soc_pct": initial_soc_pct(ps, "battery"),
        "inputs": {input_variable(port, outputs): port for port in inputs}, "outputs": list(outputs)})


def _build(ps, slave: Path, fmi: int, meta_name: str, meta: dict) -> bytes:
    """A pythonfmu (FMI 2.0) or pythonfmu3 (``fmi`` 3: FMI 3.0) FMU of the ``slave`` script with the
    vehicle's parameter set and ``meta`` as its resources, as the bytes of the file."""
    from hdhils.params import dumps_toml

    if fmi == 3:
        need_fmi_extra("pythonfmu3")
        from pythonfmu3.builder import FmuBuilder
    else:
        need_fmi_extra("pythonfmu")
        from pythonfmu.builder import FmuBuilder

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "vehicle.toml").write_text(dumps_toml(ps), encoding="utf-8")
        (tmp / meta_name).write_text(json.dumps({**meta, "hdhils_version": __version__,
                                                 "parameters_sha256": ps.sha256()}), encoding="utf-8")
        # a module name of each version's: the FMUs' Python runs in one interpreter, whose module cache
        # would give a later FMU of the other version the first one's script
        script = tmp / f"{slave.stem}_fmi{fmi}.py"
        source = slave.read_text(encoding="utf-8")
        script.write_text(source.replace("\nFMI = 2  #", f"\nFMI = {fmi}  #", 1), encoding="utf-8")
        built = FmuBuilder.build_FMU(script, dest=tmp / "dist", project_files=[tmp / "vehicle.toml", tmp / meta_name])
        fmu = Path(built).read_bytes()
        return with_initial_unknowns(fmu) if fmi == 2 else fmu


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
