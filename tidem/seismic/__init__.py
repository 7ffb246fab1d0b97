"""Seismic shaking of fills from their base (seed 004 §4): base signals
(signals.py), the driven base with monitors (shaking.py), Newmark's sliding
block (newmark.py) and the dyke case (cases.py)."""

from .newmark import newmark_estimate, sliding_block
from .shaking import ShakeResult, default_monitors, pseudo_static_yield, shake
from .signals import G, HarmonicSignal, RecordSignal, read_record, signal_from_spec

__all__ = ["G", "HarmonicSignal", "RecordSignal", "read_record", "signal_from_spec", "shake",
           "ShakeResult", "default_monitors", "pseudo_static_yield", "sliding_block",
           "newmark_estimate"]
