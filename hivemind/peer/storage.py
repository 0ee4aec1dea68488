"""Storage vectors (section 5.2.2): one per shared value, one slot per robot id.

Slot r of vector i holds robot r's latest value i, or the value's "invalid"
marker (never heard, dead, or the robot itself sent nothing valid).
Aggregation reads ``view(i)``, where invalid slots read as ``None``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from hivemind.peer.kinds import ValueDecl


class StorageVectors:
    def __init__(self, decls: Sequence[ValueDecl], max_team: int) -> None:
        self.decls = tuple(decls)
        self.max_team = max_team
        self._slots: list[list[Any]] = [[d.invalid] * max_team for d in self.decls]

    def store(self, robot: int, values: Sequence[Any]) -> None:
        for vector, value in zip(self._slots, values, strict=True):
            vector[robot] = value

    def set(self, index: int, robot: int, value: Any) -> None:
        self._slots[index][robot] = value

    def get(self, index: int, robot: int) -> Any:
        return self._slots[index][robot]

    def row(self, robot: int) -> list[Any]:
        return [vector[robot] for vector in self._slots]

    def invalidate(self, robot: int) -> None:
        for decl, vector in zip(self.decls, self._slots, strict=True):
            vector[robot] = decl.invalid

    def vector(self, index: int) -> tuple[Any, ...]:
        """The raw slots, invalid markers included."""
        return tuple(self._slots[index])

    def view(self, index: int) -> Sequence[Any]:
        """The slots as aggregation sees them: ``None`` wherever invalid."""
        vector = self._slots[index]
        invalid = self.decls[index].invalid
        if invalid is None:
            return vector
        return [None if v == invalid else v for v in vector]
