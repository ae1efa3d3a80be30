"""User-facing errors: the CLI prints them without a traceback and exits 1.

Every error names where the problem is (file and line, or key) and what was expected.
"""
from __future__ import annotations

from dataclasses import dataclass


class HdhilsError(Exception):
    """A mistake in the user's input; its message is complete and shown as is."""


@dataclass(frozen=True)
class Problem:
    """One validation finding: where (``file:line`` or ``file``), which key, what is wrong."""

    where: str
    key: str
    message: str

    def __str__(self) -> str:
        head = f"{self.where}: " if self.where else ""
        key = f"{self.key}: " if self.key else ""
        return f"{head}{key}{self.message}"


class ValidationError(HdhilsError):
    """One or more problems in a parameter file, printed one per line."""

    def __init__(self, problems: list[Problem]):
        self.problems = list(problems)
        super().__init__("\n".join(str(p) for p in self.problems))
