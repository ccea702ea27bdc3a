"""What an export wrote: :class:`ExportResult`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True, slots=True)
class ExportResult:
    """What an export wrote."""

    path: str
    count: int
    note: str = ""

    def as_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        return {"path": self.path, "count": self.count, "note": self.note}
