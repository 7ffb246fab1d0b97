"""Lab tests as state machines of phases.

A test is a list of :class:`Phase` objects run in order (e.g. consolidate ->
shear -> unload -> done).  A phase sets the walls up when it starts
(``enter``), and ends when its switch condition holds (``done``, checked every
``check_every`` steps) or after ``max_steps``.  Between checks the World runs on
its own: the servo works inside the step kernel and :class:`LabTest` only
refreshes its target forces (areas change as the specimen deforms).

:class:`LabTest` records a history row every ``history_every`` steps and at the
end of every phase (``history.csv`` via :class:`tidem.io.HistoryWriter`), PNG
snapshots every ``snapshot_every`` steps and at the end of each phase
(``snapshots/``), and ``summary.json``.  A test type (biaxial, triaxial,
oedometer, cyclic) subclasses it and provides ``phases()``, ``measure()``
(the row) and ``summary()``; or a script passes ``phases=`` and ``measure=``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from .. import io as tio
from . import measures as M


class ProtocolError(RuntimeError):
    """A phase of a lab test could not finish (its switch condition never held)."""


@dataclass
class Phase:
    """One phase of a test.

    ``enter(test)``: set walls and servo up.  ``done(test) -> bool``: the switch
    condition, checked every ``check_every`` steps (None: run ``max_steps``).
    ``each(test)``: called after every ``check_every`` steps, before ``done``
    (a loading programme: ramps, cyclic targets).  ``max_steps``: limit; reaching
    it raises :class:`ProtocolError`, or goes on to the next phase with
    ``on_limit="next"``.  ``leave(test)``: clean up.  ``info``: what the phase
    reports in summary.json (a callable ``info["why"](test)`` explains a failure)."""

    name: str
    enter: Callable | None = None
    done: Callable | None = None
    max_steps: int | None = None
    on_limit: str = "error"
    check_every: int | None = None
    each: Callable | None = None
    leave: Callable | None = None
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.on_limit not in ("error", "next"):
            raise ValueError(f"phase {self.name!r}: on_limit must be 'error' or 'next'")
        if self.done is None and self.max_steps is None:
            raise ValueError(f"phase {self.name!r} needs a switch condition (done) or max_steps")


SNAPSHOT_FIELDS = ("speed", "contacts", "radius", "generation", "broken")


class LabTest:
    """Runs phases on a sample (``sample.world``, ``sample.specimen``, ``sample.servo``).

    During a run a phase's callbacks may read: ``test.world``, ``test.specimen``,
    ``test.servo``, ``test.phase`` (the current Phase), ``test.phase_index``,
    ``test.phase_start`` (step the phase began), ``test.steps_in_phase``,
    ``test.rows`` (history rows so far), ``test.column(name)``, ``test.state``
    (a dict a test type may use for its controller memory).
    """

    name = "labtest"

    def __init__(self, sample, phases: list[Phase] | None = None, measure: Callable | None = None,
                 history_every: int = 200, snapshot_every: int | None = None,
                 check_every: int = 50, snapshot_field: str = "speed", snapshots: bool = True):
        for label, val in (("history_every", history_every), ("check_every", check_every)):
            if not (isinstance(val, (int, np.integer)) and val >= 1):
                raise ValueError(f"{self.name}: {label} must be a whole number >= 1, got {val}")
        if snapshot_field not in SNAPSHOT_FIELDS:
            raise ValueError(f"{self.name}: snapshot_field {snapshot_field!r} is not one of "
                             f"{', '.join(SNAPSHOT_FIELDS)}")
        self.sample = sample
        self.world = sample.world
        self.specimen = sample.specimen
        self.servo = sample.servo
        self._phases = phases
        self._measure = measure
        self.history_every = int(history_every)
        self.snapshot_every = snapshot_every
        self.check_every = int(check_every)
        self.snapshot_field = snapshot_field
        self.snapshots = snapshots
        self.rows: list[dict] = []
        # more history columns: functions returning a dict (e.g. breakage bookkeeping)
        self.extra_measures: list[Callable] = []
        self.state: dict = {}
        self.phase: Phase | None = None
        self.phase_index = -1
        self.phase_start = 0
        self.phase_log: list[dict] = []
        self.out: Path | None = None
        self._writer = None

    # ------------------------------------------------------------------ to override
    def phases(self) -> list[Phase]:
        if self._phases is None:
            raise NotImplementedError(f"{type(self).__name__} defines no phases")
        return self._phases

    def measure(self) -> dict:
        """The values of one history row (besides step, time, phase)."""
        return self._measure(self) if self._measure is not None else {}

    def summary(self) -> dict:
        return {}

    # ------------------------------------------------------------------ running
    @property
    def steps_in_phase(self) -> int:
        return self.world.step_count - self.phase_start

    def column(self, name: str) -> np.ndarray:
        return np.array([row[name] for row in self.rows], float)

    def run(self, out_dir=None) -> dict:
        """Run every phase; returns the history as arrays (one per column) and
        writes ``history.csv``, ``snapshots/*.png``, ``summary.json`` to ``out_dir``."""
        self.out = None if out_dir is None else Path(out_dir)
        if self.out is not None:
            (self.out / "snapshots").mkdir(parents=True, exist_ok=True)
        self.rows = []
        self.phase_log = []
        try:
            for index, phase in enumerate(self.phases()):
                self._run_phase(index, phase)
        finally:
            if self._writer is not None:
                self._writer.close()
                self._writer = None
        result = self.history()
        if self.out is not None:
            info = {"test": self.name, "phases": self.phase_log, **tio.jsonable(self.summary())}
            tio.atomic_write_text(self.out / "summary.json", json.dumps(info, indent=2) + "\n")
        return result

    def history(self) -> dict:
        if not self.rows:
            return {}
        return {key: np.array([row[key] for row in self.rows]) for key in self.rows[0]}

    def _run_phase(self, index: int, phase: Phase):
        w = self.world
        self.phase, self.phase_index, self.phase_start = phase, index, w.step_count
        if phase.enter is not None:
            phase.enter(self)
        self.servo.refresh()
        every = phase.check_every or self.check_every
        ended = "done"
        while True:
            if phase.done is not None and self.steps_in_phase > 0 and phase.done(self):
                break
            if phase.max_steps is not None and self.steps_in_phase >= phase.max_steps:
                if phase.on_limit == "error":
                    raise ProtocolError(f"{self.name}: phase {phase.name!r} did not finish in "
                                        f"{phase.max_steps} steps{self._why(phase)}")
                ended = "max_steps"
                break
            w.run(steps=self._chunk(every, phase))
            if phase.each is not None:
                phase.each(self)
            self.servo.refresh()
            step = w.step_count
            if step % self.history_every == 0:
                self.record()
            if self.snapshot_every and step % self.snapshot_every == 0:
                self.snapshot()
        if not self.rows or self.rows[-1]["step"] != w.step_count:
            self.record()
        if phase.leave is not None:
            phase.leave(self)
        self.phase_log.append({"name": phase.name, "start_step": self.phase_start,
                               "end_step": w.step_count, "ended": ended, **tio.jsonable(phase.info)})
        self.snapshot(tag=phase.name)

    def _chunk(self, every: int, phase: Phase) -> int:
        step = self.world.step_count
        n = every
        n = min(n, self.history_every - step % self.history_every)
        if self.snapshot_every:
            n = min(n, self.snapshot_every - step % self.snapshot_every)
        if phase.max_steps is not None:
            n = min(n, phase.max_steps - self.steps_in_phase)
        return max(1, n)

    def _why(self, phase: Phase) -> str:
        why = phase.info.get("why")
        return f" ({why(self)})" if callable(why) else ""

    # ------------------------------------------------------------------ output
    def record(self) -> dict:
        w = self.world
        row = {"step": w.step_count, "time": w.time, "phase": self.phase_index}
        row.update(self.measure())
        for extra in self.extra_measures:
            row.update(extra())
        self.rows.append(row)
        if self.out is not None:
            if self._writer is None:
                self._writer = tio.HistoryWriter(self.out / "history.csv", list(row))
            self._writer.append(row)
        return row

    def snapshot(self, tag: str | None = None):
        if self.out is None or not self.snapshots:
            return None
        w = self.world
        x, r = w.positions, w.radii
        if self.snapshot_field == "speed":
            values, label = np.linalg.norm(w.velocities, axis=1), "speed [m/s]"
        elif self.snapshot_field == "radius":
            values, label = r, "radius [m]"
        elif self.snapshot_field == "generation":   # crushable particles (tidem.breakage)
            frm = getattr(w, "frm", None)
            values = np.zeros(w.n) if frm is None else frm.generation[: w.n].astype(float)
            label = "fragment generation"
        elif self.snapshot_field == "broken":   # bonded clusters (or fragments) that broke
            src = getattr(w, "clusters", None) or getattr(w, "frm", None)
            values = np.zeros(w.n) if src is None else np.asarray(src.broken(), float)[: w.n]
            label = "broken: 0 intact, 1 fragment, 2 loose element"
        else:
            c = w.contacts()
            values = np.bincount(np.concatenate([c["i"], c["j"]]), minlength=w.n).astype(float)
            label = "contacts"
        lo, hi = self.specimen.bounds()
        pad = 0.05 * float(np.max(hi - lo))
        name = f"snap_{w.step_count:08d}" + (f"_{tag}" if tag else "")
        path = self.out / "snapshots" / f"{name}.png"
        title = (f"{self.name}  {self.phase.name if self.phase else ''}  step {w.step_count}  "
                 f"t = {w.time:.4g} s")
        if w.dim == 2:
            tio.snapshot_2d(path, x, r, values, lo - pad, hi + pad, label=label,
                            walls=self.specimen.outline((0, 1)), title=title,
                            bodies=w.clump_of if w.n_clumps else None)   # a clump as one shape
        else:
            # the outline is drawn in the xz plane: its (x, z) vertices as 3D points
            walls = [np.insert(line, 1, 0.0, axis=1) for line in self.specimen.outline((0, 2))]
            tio.snapshot_3d(path, x, r, values, lo - pad, hi + pad, view="xz", mode="slice",
                            label=label, walls=walls, title=title)
        return path


# ---------------------------------------------------------------------- standard phases
def consolidation_phase(stress: float, tol: float = 0.005, hold_checks: int = 5,
                        max_steps: int = 200_000, walls=None, name: str = "consolidate",
                        check_every: int | None = None,
                        unbalanced: float | None = None) -> Phase:
    """Isotropic consolidation by servo: every specimen wall (or ``walls``) to
    ``stress``; done once each wall has stayed within ``tol`` (relative, 0.5 %
    by default, seed 003 §2.3) of it for ``hold_checks`` checks in a row, and,
    with ``unbalanced``, the packing is in equilibrium: its unbalanced force
    ratio (:func:`tidem.lab.measures.unbalanced_force_ratio`) below that.

    Why the equilibrium: the walls reach their stress long before the packing
    inside has settled (a frictionless dense sample in some 300 steps); friction
    restored then freezes a packing looser than the one it settles into (measured
    on 400 disks: porosity 0.169 and CN 3.84 four diameters from the walls,
    against 0.160 and 4.02 in a periodic cell consolidated to equilibrium)."""
    if not stress > 0:
        raise ValueError(f"consolidation stress must be > 0, got {stress}")

    def enter(test):
        chosen = sorted(test.specimen.walls.values()) if walls is None else list(walls)
        test.state["consolidate_walls"] = chosen
        test.state["within"] = 0
        test.servo.control(chosen, stress)

    def done(test):
        dev = test.servo.deviation(test.state["consolidate_walls"])
        test.state["within"] = test.state["within"] + 1 if dev < tol else 0
        test.state["deviation"] = dev
        if test.state["within"] < hold_checks:
            return False
        if unbalanced is None:
            return True
        w = test.world
        test.state["unbalanced"] = M.unbalanced_force_ratio(w.contact_forces(), w.n, w.dim)
        return test.state["unbalanced"] < unbalanced

    def why(test):
        out = f"stress deviation {test.state.get('deviation', math.nan):.3g} (tol {tol})"
        if unbalanced is not None:
            out += f", unbalanced force ratio {test.state.get('unbalanced', math.nan):.3g} " \
                   f"(tol {unbalanced})"
        return out

    return Phase(name, enter=enter, done=done, max_steps=max_steps, check_every=check_every,
                 info={"stress": stress, "tol": tol, "unbalanced": unbalanced, "why": why})
