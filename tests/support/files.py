"""What a command left on disk."""
from __future__ import annotations

from pathlib import Path


def paths_under(root: Path) -> set[str]:
    """Every file and directory below ``root``, as paths relative to it."""
    return {str(p.relative_to(root)) for p in root.rglob("*")}
