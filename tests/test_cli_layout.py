"""The command line laid out as its commands are (docs/architecture.md, "Command line"): the entry
point only wires the families, which share ``common`` and ``procedure`` and import nothing upward."""
import ast
from pathlib import Path

import hdhils

SRC = Path(hdhils.__file__).parent
SHARED = {"hdhils.cli.common": set(), "hdhils.cli.procedure": {"hdhils.cli.common"}}


def _imports(path: Path) -> set[str]:
    """The hdhils.cli modules a file imports, anywhere in it (local imports too): ``from
    hdhils.cli import fuel`` the module hdhils.cli.fuel, ``from hdhils.cli.common import Parser``
    hdhils.cli.common."""
    modules = {_module(p) for p in (SRC / "cli").glob("*.py")}
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            names = [f"{node.module}.{a.name}" if f"{node.module}.{a.name}" in modules else node.module
                     for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        found |= {n for n in names if n == "hdhils.cli" or n.startswith("hdhils.cli.")}
    return found


def _module(path: Path) -> str:
    parts = path.relative_to(SRC.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def test_no_module_of_the_cli_imports_upward():
    families = {_module(p) for p in (SRC / "cli").glob("*.py")} - set(SHARED) - {"hdhils.cli"}
    assert {"hdhils.cli.fuel", "hdhils.cli.hil", "hdhils.cli.verify"} <= families
    for path in sorted((SRC / "cli").glob("*.py")):
        name = _module(path)
        imported = _imports(path) - {name}
        if name == "hdhils.cli":
            assert imported <= families | set(SHARED), imported
        elif name in SHARED:
            assert imported <= SHARED[name], f"{name} imports {imported - SHARED[name]}"
        else:
            assert imported <= set(SHARED), f"{name} imports {imported - set(SHARED)}"


def test_nothing_outside_the_cli_imports_it():
    outside = [p for p in SRC.rglob("*.py") if "cli" not in p.relative_to(SRC).parts[:1]]
    assert len(outside) > 50
    offenders = {_module(p): _imports(p) for p in outside if _imports(p)}
    assert offenders == {"hdhils.__main__": {"hdhils.cli"}}
