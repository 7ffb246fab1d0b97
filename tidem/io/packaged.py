"""Case files shipped with tidem (``tidem/data/<folder>/NAME.yaml``), found by name."""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from .schema import CaseError

__all__ = ["builtin_names", "resolve_builtin"]


def builtin_names(folder: str) -> list[str]:
    """Names of the YAML files shipped in ``tidem/data/<folder>``."""
    here = resources.files("tidem") / "data" / folder
    return sorted(p.name[:-5] for p in here.iterdir() if p.name.endswith(".yaml"))


def resolve_builtin(name_or_path, folder: str, what: str = "case") -> Path:
    """A file path as given, or the shipped ``tidem/data/<folder>/NAME.yaml`` for a
    bare name (``settle_2d``, ``cases/settle_2d.yaml``'s stem); a one-line error
    naming the built-in ones otherwise."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    name = str(name_or_path)
    stem = path.name[:-5] if path.name.endswith(".yaml") else path.name
    candidate = resources.files("tidem") / "data" / folder / f"{stem}.yaml"
    if candidate.is_file() and (folder != "cases" or (os.sep not in name and "/" not in name)):
        return Path(str(candidate))
    raise CaseError("", f"no {what} file {name!r}, and no built-in one of that name "
                        f"(built-in: {', '.join(builtin_names(folder))})")
