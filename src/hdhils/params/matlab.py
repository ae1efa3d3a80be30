"""A safe reader and writer for the MATLAB subset of the official parameter files.

The SILS reference parameters (Kokujikan No. 281, Ch.1 §8, Attached Sheets 1–2) are MATLAB
scripts: ``set_parame_p.m`` assigns the vehicle constants and calls ``map_para_p;``, the map
file beside it. This module executes that subset without MATLAB and without ``eval``:

* assignments ``name = expr`` and slice assignments ``name(1:10,1:11,2) = [...]`` (arrays grow
  with zeros as in MATLAB; the right side must fit the indexed region);
* ``%`` comments, ``...`` continuations, ``clear``, and a bare name that runs ``name.m`` found
  beside the calling file;
* numbers, earlier variables, ``+ - * / ^ .* ./ .^``, unary signs, parentheses, transpose ``'``,
  ranges ``a:b`` / ``a:s:b``, and matrices with spaces/commas between elements and
  semicolons/newlines between rows (MATLAB's rule that ``[1 -2]`` holds two elements).

Anything else (strings, function calls, indexing reads, control flow) is an error naming the
file and line. Values are float64 arrays with at least two dimensions, as in MATLAB.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hdhils.errors import HdhilsError

_MAX_SCRIPT_DEPTH = 8


class MatlabError(HdhilsError):
    """A construct outside the supported subset, or an invalid operation, at a file and line."""

    def __init__(self, path: Path | str, line: int, message: str):
        self.path, self.line = str(path), line
        super().__init__(f"{path}:{line}: {message}")


@dataclass(frozen=True)
class Binding:
    """A variable's value and where it was last assigned."""

    value: np.ndarray
    path: Path
    line: int


@dataclass
class Workspace:
    """The variables a script left behind, in order of first assignment."""

    variables: dict[str, Binding] = field(default_factory=dict)
    scripts: list[Path] = field(default_factory=list)


# --------------------------------------------------------------------------- tokens
@dataclass(frozen=True)
class _Tok:
    kind: str  # NUM, ID, OP, NL (row/statement break), EOF
    text: str
    line: int
    space_before: bool


_NUMBER = re.compile(r"(\d+\.?\d*|\.\d+)([eEdD][+-]?\d+)?")
_IDENT = re.compile(r"[A-Za-z_]\w*")
_OPERATORS = (".*", "./", ".^", ".'", "+", "-", "*", "/", "^", "(", ")", "[", "]", ",", ";", "=", ":", "'")


def _tokenize(text: str, path: Path) -> list[_Tok]:
    toks: list[_Tok] = []
    line, i, n = 1, 0, len(text)
    space = False
    while i < n:
        c = text[i]
        if c in " \t\r":
            i += 1
            space = True
        elif c == "%":
            while i < n and text[i] != "\n":
                i += 1
        elif c == "\n":
            toks.append(_Tok("NL", "\n", line, space))
            line += 1
            i += 1
            space = False
        elif text.startswith("...", i):
            while i < n and text[i] != "\n":  # the rest of the line is a comment
                i += 1
            i += 1
            line += 1
            space = True
        elif c.isdigit() or (c == "." and i + 1 < n and text[i + 1].isdigit()):
            m = _NUMBER.match(text, i)
            toks.append(_Tok("NUM", m.group(0).replace("d", "e").replace("D", "e"), line, space))
            i = m.end()
            space = False
            if i < n and (text[i].isalpha() or text[i] == "_"):
                word = _IDENT.match(text, i).group(0)
                raise MatlabError(path, line, f"'{m.group(0)}{word}' is neither a number nor a name")
        elif c.isalpha() or c == "_":
            m = _IDENT.match(text, i)
            toks.append(_Tok("ID", m.group(0), line, space))
            i = m.end()
            space = False
        else:
            op = next((o for o in _OPERATORS if text.startswith(o, i)), None)
            if op is None:
                raise MatlabError(path, line, f"unsupported character {c!r}")
            if op in ("'", ".'"):
                prev = toks[-1] if toks else None
                after_operand = prev is not None and not space and (
                    prev.kind in ("NUM", "ID") or prev.text in (")", "]", "'", ".'"))
                if not after_operand:
                    raise MatlabError(path, line, "strings are not supported (a quote that is not a transpose)")
                op = "'"
            toks.append(_Tok("OP", op, line, space))
            i += len(op)
            space = False
    toks.append(_Tok("EOF", "", line, space))
    return toks


# --------------------------------------------------------------------------- values
def _scalar(x: float) -> np.ndarray:
    return np.array([[float(x)]])


def _is_scalar(a: np.ndarray) -> bool:
    return a.size == 1


class _Interpreter:
    def __init__(self, path: Path, workspace: Workspace, depth: int):
        self.path = path
        self.ws = workspace
        self.depth = depth
        self.toks = _tokenize(path.read_text(encoding="utf-8", errors="replace"), path)
        self.pos = 0
        self.in_matrix = [False]

    # token helpers
    @property
    def tok(self) -> _Tok:
        return self.toks[self.pos]

    def _peek(self, k: int = 1) -> _Tok:
        return self.toks[min(self.pos + k, len(self.toks) - 1)]

    def _advance(self) -> _Tok:
        t = self.toks[self.pos]
        self.pos += 1
        return t

    def _is(self, text: str) -> bool:
        return self.tok.kind == "OP" and self.tok.text == text

    def _expect(self, text: str) -> _Tok:
        if not self._is(text):
            found = self.tok.text if self.tok.kind not in ("NL", "EOF") else "end of line"
            self._fail(f"expected '{text}', found {found!r}")
        return self._advance()

    def _fail(self, message: str, line: int | None = None):
        raise MatlabError(self.path, self.tok.line if line is None else line, message)

    # statements
    def run(self) -> None:
        while self.tok.kind != "EOF":
            if self.tok.kind == "NL" or self._is(";") or self._is(","):
                self._advance()
                continue
            self._statement()

    def _end_of_statement(self) -> None:
        if self.tok.kind in ("NL", "EOF") or self._is(";") or self._is(","):
            if self.tok.kind != "EOF":
                self._advance()
            return
        self._fail(f"unexpected {self.tok.text!r} after the statement")

    def _statement(self) -> None:
        t = self.tok
        if t.kind != "ID":
            self._fail(f"a statement must start with a name, found {t.text!r}")
        nxt = self._peek()
        if nxt.kind == "OP" and nxt.text == "=":
            self._advance()
            self._advance()
            value = self._expression()
            self._end_of_statement()
            self._bind(t.text, value, t.line)
        elif nxt.kind == "OP" and nxt.text == "(":
            self._advance()
            self._advance()
            self.in_matrix.append(False)
            index = self._index_list(t.text)
            self.in_matrix.pop()
            self._expect(")")
            if not self._is("="):
                self._fail(f"'{t.text}(...)' is only supported as the target of an assignment")
            self._advance()
            value = self._expression()
            self._end_of_statement()
            self._assign_slice(t.text, index, value, t.line)
        else:
            self._advance()
            if self.tok.kind not in ("NL", "EOF") and not self._is(";") and not self._is(","):
                self._fail(f"command syntax '{t.text} {self.tok.text} ...' is not supported")
            self._end_of_statement()
            self._command(t.text, t.line)

    def _command(self, name: str, line: int) -> None:
        if name == "clear":
            self.ws.variables.clear()
        elif name in self.ws.variables:
            pass  # displaying a variable has no effect here
        else:
            script = self.path.parent / f"{name}.m"
            if not script.is_file():
                raise MatlabError(self.path, line,
                                  f"'{name}' is not a variable, and {script.name} was not found beside "
                                  f"{self.path.name} (looked in {self.path.parent})")
            if self.depth >= _MAX_SCRIPT_DEPTH:
                raise MatlabError(self.path, line, f"scripts nested deeper than {_MAX_SCRIPT_DEPTH} (a loop?)")
            _Interpreter(script, self.ws, self.depth + 1).run()
            self.ws.scripts.append(script)

    def _bind(self, name: str, value: np.ndarray, line: int) -> None:
        if not np.all(np.isfinite(value)):
            self._fail(f"{name}: value is not finite (NaN or Inf)", line)
        self.ws.variables[name] = Binding(value, self.path, line)  # keeps first-assignment order

    def _index_list(self, name: str) -> list:
        items = []
        while True:
            if self._is(":") and (self._peek().text in (",", ")")):
                self._advance()
                items.append(None)  # whole dimension
            else:
                items.append(self._range())
            if self._is(","):
                self._advance()
                continue
            return items

    def _assign_slice(self, name: str, index: list, value: np.ndarray, line: int) -> None:
        old = self.ws.variables.get(name)
        current = old.value if old is not None else None
        if len(index) == 1:
            if current is not None and current.ndim == 2 and current.shape[1] == 1 and current.shape[0] > 1:
                index = [index[0], _scalar(1)]  # column vector: linear index runs down the rows
            elif current is None or (current.ndim == 2 and current.shape[0] == 1):
                index = [_scalar(1), index[0]]  # new variable or row vector: a row
            else:
                self._fail(f"{name}: linear indexing into a {current.shape} array is not supported", line)
        dims = max(len(index), current.ndim if current is not None else 2)
        positions = []
        for d in range(dims):
            spec = index[d] if d < len(index) else _scalar(1)
            if spec is None:
                if current is None or d >= current.ndim:
                    self._fail(f"{name}: ':' needs an existing dimension {d + 1}", line)
                positions.append(np.arange(current.shape[d]))
                continue
            flat = spec.ravel()
            if flat.size == 0 or np.any(flat < 1) or np.any(flat != np.round(flat)):
                self._fail(f"{name}: indices must be positive whole numbers, found {flat.tolist()}", line)
            positions.append(flat.astype(np.int64) - 1)
        shape = [int(p.max()) + 1 for p in positions]
        if current is not None:
            cur = current.reshape(current.shape + (1,) * (dims - current.ndim))
            shape = [max(s, c) for s, c in zip(shape, cur.shape)]
            target = np.zeros(shape)
            target[tuple(slice(0, c) for c in cur.shape)] = cur
        else:
            target = np.zeros(shape)
        region = tuple(len(p) for p in positions)
        if _is_scalar(value):
            block = np.full(region, value.ravel()[0])
        else:
            want = [s for s in region if s != 1]
            have = [s for s in value.shape if s != 1]
            if want != have:
                self._fail(f"{name}: the indexed region is {'x'.join(map(str, region))} but the value is "
                           f"{'x'.join(map(str, value.shape))}", line)
            block = value.reshape(region)
        target[np.ix_(*positions)] = block
        while target.ndim > 2 and target.shape[-1] == 1:  # MATLAB drops trailing singleton dims
            target = target[..., 0]
        self._bind(name, target, line)

    # expressions: range > additive > multiplicative > unary > power > postfix > primary
    def _expression(self) -> np.ndarray:
        return self._range()

    def _range(self) -> np.ndarray:
        start = self._additive()
        if not self._is(":"):
            return start
        line = self.tok.line
        self._advance()
        second = self._additive()
        if self._is(":"):
            self._advance()
            step, stop = second, self._additive()
        else:
            step, stop = _scalar(1), second
        if not (_is_scalar(start) and _is_scalar(step) and _is_scalar(stop)):
            self._fail("range bounds must be scalars", line)
        a, s, b = float(start.ravel()[0]), float(step.ravel()[0]), float(stop.ravel()[0])
        if s == 0:
            self._fail("range step must not be zero", line)
        count = max(0, int(math.floor((b - a) / s + 1e-10)) + 1)
        return (a + s * np.arange(count)).reshape(1, count)

    def _element_break(self) -> bool:
        """Inside brackets, ``a -b`` is two elements: a sign after a space and before none."""
        t = self.tok
        return (self.in_matrix[-1] and t.space_before and t.kind == "OP" and t.text in "+-"
                and not self._peek().space_before)

    def _additive(self) -> np.ndarray:
        left = self._multiplicative()
        while (self._is("+") or self._is("-")) and not self._element_break():
            op = self._advance()
            right = self._multiplicative()
            left = self._elementwise(op, left, right, np.add if op.text == "+" else np.subtract)
        return left

    def _multiplicative(self) -> np.ndarray:
        left = self._unary()
        while any(self._is(o) for o in ("*", "/", ".*", "./")):
            op = self._advance()
            right = self._unary()
            if op.text == ".*":
                left = self._elementwise(op, left, right, np.multiply)
            elif op.text == "./":
                left = self._elementwise(op, left, right, np.divide)
            elif op.text == "*":
                if _is_scalar(left) or _is_scalar(right):
                    left = self._elementwise(op, left, right, np.multiply)
                elif left.ndim == right.ndim == 2 and left.shape[1] == right.shape[0]:
                    left = left @ right
                else:
                    self._fail(f"matrix product of {left.shape} and {right.shape}", op.line)
            else:
                if not _is_scalar(right):
                    self._fail("division by a matrix is not supported", op.line)
                left = self._elementwise(op, left, right, np.divide)
        return left

    def _unary(self) -> np.ndarray:
        if self._is("-") or self._is("+"):
            op = self._advance()
            value = self._unary()
            return -value if op.text == "-" else value
        return self._power()

    def _power(self) -> np.ndarray:
        base = self._postfix()
        while self._is("^") or self._is(".^"):
            op = self._advance()
            sign = 1.0
            while self._is("-") or self._is("+"):  # MATLAB accepts 10^-3
                sign *= -1.0 if self._advance().text == "-" else 1.0
            exponent = self._postfix() * sign
            if op.text == "^" and not (_is_scalar(base) and _is_scalar(exponent)):
                self._fail("'^' of a matrix is not supported (use '.^')", op.line)
            base = self._elementwise(op, base, exponent, np.power)
        return base

    def _postfix(self) -> np.ndarray:
        value = self._primary()
        while self._is("'") and not self.tok.space_before:
            op = self._advance()
            if value.ndim != 2:
                self._fail(f"transpose of a {value.ndim}-D array", op.line)
            value = value.T.copy()
        return value

    def _primary(self) -> np.ndarray:
        t = self.tok
        if t.kind == "NUM":
            self._advance()
            return _scalar(float(t.text))
        if t.kind == "ID":
            self._advance()
            if self._is("(") and not (self.in_matrix[-1] and self.tok.space_before):
                self._fail(f"'{t.text}(...)': function calls and indexing are not supported", t.line)
            binding = self.ws.variables.get(t.text)
            if binding is None:
                self._fail(f"'{t.text}' is not defined (no earlier assignment)", t.line)
            return binding.value
        if self._is("("):
            self._advance()
            self.in_matrix.append(False)
            value = self._expression()
            self.in_matrix.pop()
            self._expect(")")
            return value
        if self._is("["):
            return self._matrix()
        found = "end of line" if t.kind in ("NL", "EOF") else repr(t.text)
        self._fail(f"expected a value, found {found}")

    def _matrix(self) -> np.ndarray:
        open_line = self._advance().line  # '['
        self.in_matrix.append(True)
        rows: list[tuple[int, list[np.ndarray]]] = []
        row: list[np.ndarray] = []
        row_line = self.tok.line
        while True:
            t = self.tok
            if t.kind == "EOF":
                self._fail("matrix opened here is not closed with ']'", open_line)
            if self._is("]"):
                self._advance()
                break
            if t.kind == "NL" or self._is(";"):
                self._advance()
                if row:
                    rows.append((row_line, row))
                row, row_line = [], self.tok.line
                continue
            if self._is(","):
                self._advance()
                continue
            if not row:
                row_line = t.line
            row.append(self._expression())
        if row:
            rows.append((row_line, row))
        self.in_matrix.pop()
        if not rows:
            return np.zeros((0, 0))
        blocks = []
        for line, items in rows:
            items = [a for a in items if a.size]
            heights = {a.shape[0] for a in items}
            if len(heights) > 1 or any(a.ndim != 2 for a in items):
                self._fail("elements of a matrix row have different heights", line)
            blocks.append((line, np.hstack(items) if items else np.zeros((0, 0))))
        width = blocks[0][1].shape[1]
        for line, b in blocks:
            if b.shape[1] != width:
                self._fail(f"matrix row has {b.shape[1]} values, the first row has {width}", line)
        return np.vstack([b for _, b in blocks])

    def _elementwise(self, op: _Tok, a: np.ndarray, b: np.ndarray, fn) -> np.ndarray:
        if not (_is_scalar(a) or _is_scalar(b) or a.shape == b.shape):
            self._fail(f"'{op.text}' of arrays of different sizes {a.shape} and {b.shape}", op.line)
        if _is_scalar(a) and not _is_scalar(b):
            a = a.ravel()[0]
        elif _is_scalar(b) and not _is_scalar(a):
            b = b.ravel()[0]
        with np.errstate(all="ignore"):
            return np.asarray(fn(a, b), dtype=float)


def run_script(path: Path | str) -> Workspace:
    """Execute a parameter script (and the scripts it names) and return its variables."""
    path = Path(path)
    if not path.is_file():
        raise HdhilsError(f"{path}: no such file")
    ws = Workspace(scripts=[path])
    _Interpreter(path, ws, 0).run()
    return ws


# --------------------------------------------------------------------------- writing
def format_number(x: float) -> str:
    """Shortest text that reads back to the same float64."""
    x = float(x)
    if x == int(x) and abs(x) < 1e15:
        return str(int(x))
    return repr(x)


def format_assignment(name: str, value: np.ndarray | float, comment: str = "") -> str:
    """``name = ...;`` in the style of the official files; 3-D arrays as one slice per layer."""
    tail = f" % {comment}" if comment else ""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return f"{name} = {format_number(arr)};{tail}\n"
    if arr.ndim == 1:
        return f"{name} = [{' '.join(format_number(v) for v in arr)}];{tail}\n"
    if arr.ndim == 2:
        rows = ";\n".join(" ".join(format_number(v) for v in r) for r in arr)
        return f"{name} = [{tail}\n{rows}];\n"
    if arr.ndim == 3:
        n, m, layers = arr.shape
        out = [f"% {comment}\n"] if comment else []
        for k in range(layers):
            rows = ";\n".join(" ".join(format_number(v) for v in r) for r in arr[:, :, k])
            out.append(f"{name}(1:{n},1:{m},{k + 1}) = [\n{rows}];\n")
        return "".join(out)
    raise ValueError(f"{name}: cannot write a {arr.ndim}-D array")
