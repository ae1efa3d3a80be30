"""Parameter sets of the HEV models for approval (Kokujikan No. 281, Ch.1 §6, §10, Attached Sheets 1–2)."""
from hdhils.params.io import dumps_m, dumps_toml, export_m, import_m, load, load_toml, reference, save_toml
from hdhils.params.paramset import ParameterSet
from hdhils.params.schema import MODELS, SCHEMAS, ParamSpec

__all__ = ["MODELS", "SCHEMAS", "ParamSpec", "ParameterSet", "dumps_m", "dumps_toml", "export_m", "import_m",
           "load", "load_toml", "reference", "save_toml"]
