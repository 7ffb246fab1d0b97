"""Progress bar only on an interactive terminal."""

import io
import sys

from tidem.io.progress import NullProgress, progress


class FakeTerminal(io.StringIO):
    def isatty(self):
        return True


def test_disabled_or_not_a_terminal_gives_a_silent_object(monkeypatch):
    stream = io.StringIO()
    monkeypatch.setattr(sys, "stderr", stream)
    for bar in (progress(10), progress(10, enabled=False)):
        assert isinstance(bar, NullProgress)
        bar.update(3)
        bar.set_postfix(t=1.0)
        bar.close()
    assert stream.getvalue() == ""


def test_terminal_gets_a_tqdm_bar(monkeypatch):
    terminal = FakeTerminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    with progress(4, desc="settle") as bar:
        bar.update(2)
        bar.update(2)
    assert not isinstance(bar, NullProgress)
    assert "settle" in terminal.getvalue() and "4/4" in terminal.getvalue()
    assert isinstance(progress(4, enabled=False), NullProgress)
