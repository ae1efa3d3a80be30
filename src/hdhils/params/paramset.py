"""Typed, validated parameter sets for the parallel and series HEV models (Ch.1 §6, §10).

A :class:`ParameterSet` is built from raw values (from TOML or from the MATLAB files) by
:func:`build`, which checks every value against the schema — kind, shape against its axes,
strictly increasing axes, finite numbers, physical range — and reports every problem with its
place (file and line, or key) before anything is used.
"""
from __future__ import annotations

import difflib
import hashlib
import json
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from hdhils.errors import Problem, ValidationError
from hdhils.params.schema import GROUPS, MODELS, SCHEMAS, ParamSpec, cross_checks

Value = int | float | np.ndarray


@dataclass(frozen=True)
class RawValue:
    """A value as read from a file, with where it was read (``file:line`` or ``file``)."""

    value: Any
    where: str


class Group:
    """Read-only attribute view of one component's parameters (``ps.engine.eg_tq_map``)."""

    def __init__(self, name: str, values: Mapping[str, Value]):
        object.__setattr__(self, "_name", name)
        object.__setattr__(self, "_values", values)

    def __getattr__(self, key: str) -> Value:
        if key in ("_name", "_values"):  # not set yet (a copy being made): no recursion through them
            raise AttributeError(key)
        try:
            return self._values[key]
        except KeyError:
            raise AttributeError(f"group '{self._name}' has no parameter '{key}'") from None

    def __setattr__(self, key, value):
        raise AttributeError("parameter sets are read-only")

    def __iter__(self):
        return iter(self._values)

    def __dir__(self):
        return list(self._values)


class ParameterSet:
    """A complete, validated parameter set of one model; values are read-only.

    ``ps["eg_tq_map"]`` or ``ps.engine.eg_tq_map``; ``ps.spec(name)`` gives unit and meaning.
    """

    def __init__(self, model: str, values: dict[str, Value], source: str):
        self.model = model
        self.source = source
        self.specs = SCHEMAS[model]
        self._values = MappingProxyType(dict(values))
        self._groups = {g: Group(g, MappingProxyType({n: v for n, v in values.items()
                                                      if self.specs[n].group == g}))
                        for g in GROUPS}

    def __reduce__(self):  # a set sent to another process (a batch's worker) is built anew there
        return ParameterSet, (self.model, dict(self._values), self.source)

    def __getitem__(self, name: str) -> Value:
        return self._values[name]

    def __contains__(self, name: str) -> bool:
        return name in self._values

    def __iter__(self):
        return iter(self._values)

    def __getattr__(self, name: str) -> Group:
        groups = self.__dict__.get("_groups", {})
        if name in groups:
            return groups[name]
        raise AttributeError(name)

    def spec(self, name: str) -> ParamSpec:
        return self.specs[name]

    def items(self):
        return self._values.items()

    def groups(self) -> dict[str, list[str]]:
        """Group name -> parameter names, in sheet order, for groups the model has."""
        out: dict[str, list[str]] = {}
        for name, spec in self.specs.items():
            out.setdefault(spec.group, []).append(name)
        return {g: out[g] for g in GROUPS if g in out}

    def to_jsonable(self) -> dict[str, Any]:
        """Every parameter by its Attached-Sheet name; arrays as nested lists."""
        return {name: (v.tolist() if isinstance(v, np.ndarray) else v) for name, v in self._values.items()}

    def sha256(self) -> str:
        """Identity of the values (not of the file they came from): model plus every value."""
        text = json.dumps({"model": self.model, "parameters": self.to_jsonable()}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()

    def diff(self, other: "ParameterSet") -> list[str]:
        """One line per parameter that differs (exact comparison, shapes included)."""
        if self.model != other.model:
            return [f"model: {self.model} != {other.model}"]
        lines = []
        for name in self.specs:
            a, b = self._values[name], other._values[name]
            if isinstance(a, np.ndarray):
                if a.shape != b.shape:
                    lines.append(f"{name}: shape {a.shape} != {b.shape}")
                elif not np.array_equal(a, b):
                    idx = tuple(int(i) for i in np.argwhere(a != b)[0])
                    n = int(np.count_nonzero(a != b))
                    lines.append(f"{name}: {n} value(s) differ, first at {list(idx)}: {float(a[idx])!r} != "
                                 f"{float(b[idx])!r}")
            elif a != b or type(a) is not type(b):
                lines.append(f"{name}: {a!r} != {b!r}")
        return lines


def _describe(value: Any) -> str:
    if isinstance(value, (list, np.ndarray)):
        arr = np.asarray(value, dtype=object)
        return f"an array of shape {arr.shape}"
    if isinstance(value, bool):
        return f"a boolean ({str(value).lower()})"
    if isinstance(value, str):
        return f"a string ({value!r})"
    if isinstance(value, dict):
        return "a table"
    return repr(value)


def _nested_to_array(value: Any) -> tuple[np.ndarray | None, str]:
    """Nested lists of numbers to a float array; (None, reason) if ragged or not numeric."""
    if isinstance(value, np.ndarray):
        return value.astype(float), ""

    def shape_of(v, path):
        if isinstance(v, list):
            if not v:
                return (0,)
            shapes = [shape_of(x, path + [i]) for i, x in enumerate(v)]
            for i, s in enumerate(shapes):
                if s != shapes[0]:
                    where = "".join(f"[{k}]" for k in path + [i])
                    raise ValueError(f"ragged array: element {where} has shape {s}, "
                                     f"element {''.join(f'[{k}]' for k in path + [0])} has {shapes[0]}")
            return (len(v),) + shapes[0]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            where = "".join(f"[{k}]" for k in path)
            raise ValueError(f"element {where} is {_describe(v)}, expected a number")
        return ()

    try:
        shape_of(value, [])
    except ValueError as e:
        return None, str(e)
    return np.asarray(value, dtype=float), ""


def _squeezed(shape: tuple[int, ...]) -> tuple[int, ...]:
    return tuple(s for s in shape if s != 1)


def _coerce(spec: ParamSpec, value: Any, lengths: dict[str, int]) -> tuple[Value | None, str]:
    """Convert one raw value to its typed form; (None, message) when it does not fit."""
    if spec.kind in ("int", "real"):
        if isinstance(value, np.ndarray):
            if value.size != 1:
                return None, f"expected a single number, found an array of shape {value.shape}"
            value = float(value.ravel()[0])
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return None, f"expected a number, found {_describe(value)}"
        if not np.isfinite(value):
            return None, f"expected a finite number, found {value}"
        if spec.kind == "int":
            if value != int(value):
                return None, f"expected a whole number, found {value!r}"
            return int(value), ""
        return float(value) + 0.0, ""

    if isinstance(value, (list, np.ndarray)):
        arr, why = _nested_to_array(value)
        if arr is None:
            return None, why
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        arr = np.array([float(value)])  # a one-point axis or table written as a number
    else:
        return None, f"expected an array, found {_describe(value)}"
    if not np.all(np.isfinite(arr)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        return None, f"value at {list(bad)} is {arr[bad]}, expected a finite number"
    if spec.kind == "axis":
        if len(_squeezed(arr.shape)) > 1:
            return None, f"expected a vector, found an array of shape {arr.shape}"
        arr = arr.reshape(-1)
        if arr.size == 0:
            return None, "expected at least one point, found an empty vector"
        steps = np.diff(arr)
        if np.any(steps <= 0):
            i = int(np.argmax(steps <= 0))
            return None, (f"axis must be strictly increasing, but point {i + 2} ({arr[i + 1]:g}) "
                          f"does not exceed point {i + 1} ({arr[i]:g})")
    else:
        want = tuple(lengths[a] for a in spec.axes)
        if arr.shape != want:
            if _squeezed(arr.shape) != _squeezed(want):
                axes = " x ".join(f"{a} ({lengths[a]})" for a in spec.axes)
                return None, f"shape {arr.shape} does not match its axes {axes}, expected {want}"
            arr = arr.reshape(want)
    arr = arr + 0.0  # no negative zeros from the sheets' *(-1)
    arr.setflags(write=False)
    return arr, ""


def _suggest(name: str, model: str) -> str:
    names = list(SCHEMAS[model])
    close = difflib.get_close_matches(name, names, n=1, cutoff=0.6)
    hint = f" (did you mean '{close[0]}'?)" if close else ""
    other = [m for m in MODELS if m != model and name in SCHEMAS[m]]
    if other:
        hint = f" (it is a parameter of the {other[0]} model)"
    return hint


def build(model: str, raw: Mapping[str, RawValue], source: str, where: str) -> ParameterSet:
    """Validate raw values against the model's schema; raise :class:`ValidationError` listing
    every problem (unknown, missing, wrong type or shape, out of range, inconsistent)."""
    if model not in SCHEMAS:
        raise ValidationError([Problem(where, "model", f"expected one of {', '.join(MODELS)}, found {model!r}")])
    specs = SCHEMAS[model]
    problems: list[Problem] = []
    for name, rv in raw.items():
        if name not in specs:
            problems.append(Problem(rv.where, name, f"unknown parameter for the {model} model{_suggest(name, model)}"))
    for name, spec in specs.items():
        if name not in raw:
            problems.append(Problem(where, name, f"missing required parameter [{spec.group}] "
                                                 f"({spec.meaning}, {spec.unit})"))
    values: dict[str, Value] = {}
    # axes first, so that tables can be checked against their lengths
    for name in sorted((n for n in specs if n in raw), key=lambda n: specs[n].kind != "axis"):
        spec, rv = specs[name], raw[name]
        lengths = {a: len(values[a]) for a in spec.axes if a in values}
        if spec.kind == "table" and len(lengths) != len(spec.axes):
            continue  # an axis is missing or invalid: already reported
        value, why = _coerce(spec, rv.value, lengths)
        if value is None:
            problems.append(Problem(rv.where, name, why))
            continue
        if spec.rule is not None:
            bad = spec.rule.violations(np.asarray(value))
            if np.any(bad):
                if isinstance(value, np.ndarray):
                    idx = tuple(int(i) for i in np.argwhere(bad)[0])
                    found = f"{value[idx]:g} at {list(idx)}"
                else:
                    found = f"{value:g}"
                problems.append(Problem(rv.where, name, f"expected {spec.rule.describe()} [{spec.unit}], "
                                                        f"found {found}"))
                continue
        values[name] = value
    if not problems:
        for key, message in cross_checks(model, values):
            problems.append(Problem(raw[key].where, key, message))
    if problems:
        raise ValidationError(problems)
    ordered = {name: values[name] for name in specs}
    return ParameterSet(model, ordered, source)
