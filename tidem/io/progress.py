"""Progress bar that appears only for a person watching a terminal.

Batch jobs and CI logs get no bar (a redrawn bar fills logs with noise).
"""

from __future__ import annotations

import sys

__all__ = ["progress", "NullProgress"]


class NullProgress:
    """Same interface as the tqdm bar, doing nothing."""

    def update(self, n: int = 1) -> None:
        pass

    def set_postfix(self, **values) -> None:
        pass

    def close(self) -> None:
        pass

    def __enter__(self) -> "NullProgress":
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()


def _stderr_is_terminal() -> bool:
    isatty = getattr(sys.stderr, "isatty", None)
    return bool(isatty and isatty())


def progress(total: int | None, enabled: bool = True, desc: str = ""):
    """A tqdm bar on an interactive stderr, otherwise a ``NullProgress``."""
    if not enabled or not _stderr_is_terminal():
        return NullProgress()
    try:
        from tqdm import tqdm
    except ImportError:
        return NullProgress()
    return tqdm(total=total, desc=desc or None, file=sys.stderr, dynamic_ncols=True, leave=True)
