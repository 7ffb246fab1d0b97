"""Servo-controlled walls (seed 001 eq. 9-14), run inside the step kernel.

A wall moves outwards at ``u = G (sigma_measured - sigma_target)`` (eq. 9) with
the gain ``G = alpha A / (kn_w Nc dt)`` (eq. 14, alpha = 0.5): in one step the
wall then changes its stress by at most ``alpha`` times the error (eq. 12-13).
The World evaluates the law every step in the force form
``u = alpha (F - sigma_t A) / (kn_w Nc dt)``, so this module only has to refresh
the target force ``sigma_t A`` as the specimen's area changes (:meth:`Servo.refresh`,
which the lab protocols call every few tens of steps).

Why in the kernel: a Python servo run as a World callback every step costs a
kernel launch for the forces, one for the contacts, one write per wall and a
check, and cuts the run into one-step chunks.  Measured on a 2000-disk sample
(2 CPU cores): 1.0 ms per step more than the 0.65-0.87 ms step itself (2.2-2.7x);
the in-kernel servo costs nothing measurable (within the 10 % noise).

Feed-forward (on by default, ``feed_forward_steps``; None: the plain law).  The
proportional law lags: while its wall moves at u the stress error is
u / G = u kn_w Nc dt / (alpha A), and at the onset of failure, where the lateral
walls speed up, that lag exceeds 0.5 % of sigma3 (measured 1.2 % on the hexagonal
array of tests/physics/test_lab_biaxial_hex.py).  The World therefore moves a
controlled wall at ``u = u_ff + G (sigma - sigma_t)``, where u_ff is the wall's
own servo velocity averaged over the last ``feed_forward_steps`` steps
(exponentially): the prediction that the specimen keeps deforming at its recent
rate.  The proportional term of eq. 9 then only corrects the change of that rate,
and at a steady wall speed the lag is zero.  This is a PI controller in velocity
form, the integral gain G / feed_forward_steps: the user still sets the servo by
seed 001's alpha and speed cap (as PFC's servo and YADE's stress controllers are
set, by a gain from the wall stiffness and a maximal velocity), and the only new
knob is a time window.  Anti-windup comes with it: u_ff follows the capped
velocity, so it never exceeds the cap, and it starts at 0 when a wall enters
control.  The error then follows e_{k+1} = (1 - a) e_k - J_k, J_{k+1} = J_k + a e_k / N
(a the loop gain, alpha when the gain's stiffness is right, N the window): its
poles z^2 - (2 - a) z + 1 - a + a / N = 0 are real, no overshoot, for N >= 4 / a.
N = 100 keeps that for a loop gain down to 0.04, i.e. for packings up to 12 times
softer than the stiffest contact the gain is sized for.

The speed cap keeps the servo quasi-static: by default a wall never moves faster
than the speed at which the specimen would deform at the inertial number
``max_inertial_number`` (seed 003: I = strain rate * d * sqrt(rho / p)), i.e.
``u_max = I_max L sqrt(p / rho) / d`` with L the specimen length along the wall's
axis and p the target stress.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.contact import pair_table
from ..core.contact.linear import C_ZETA, contact_stiffness_np
from .measures import grain_scales

ALPHA = 0.5              # seed 001: "in numerical simulations, alpha = 0.5"
FEED_FORWARD_STEPS = 100  # steps the feed-forward averages the wall velocity over (module doc)
FIXED_POINT_BITS = 40    # the force sum resolves its force scale / 2**40, up to 2**23 times it
DEFAULT_MAX_INERTIAL_NUMBER = 1e-3


class Servo:
    """Stress control of a specimen's walls.

    >>> servo = Servo(specimen)
    >>> servo.control(specimen.lateral_walls, stress=100e3)   # each wall to 100 kPa
    >>> servo.control(specimen.axial_walls, stress=100e3, group=True)
    >>> world.run(steps=1000); servo.refresh(); servo.stresses()

    Every specimen wall is measured (its normal force summed each step); walls
    under ``control`` move, the others keep their prescribed velocity.
    ``alpha``: eq. 12-14 (0.5); ``max_inertial_number``: sets the default speed cap
    (module doc); ``stress_scale`` [Pa]: the stress the default caps and force
    resolutions are sized for (default: the largest target);
    ``feed_forward_steps``: the feed-forward's window (module doc; None: off).
    """

    def __init__(self, specimen, alpha: float = ALPHA,
                 max_inertial_number: float = DEFAULT_MAX_INERTIAL_NUMBER,
                 stress_scale: float | None = None,
                 feed_forward_steps: float | None = FEED_FORWARD_STEPS):
        if not 0.0 < alpha <= 1.0:
            raise ValueError(f"servo alpha must be in (0, 1], got {alpha}")
        self.feed_forward_steps = _feed_forward_steps(feed_forward_steps)
        self.specimen = specimen
        self.world = specimen.world
        self.alpha = float(alpha)
        self.max_inertial_number = float(max_inertial_number)
        self.stress_scale = stress_scale
        self.targets: dict[int, float] = {}     # wall -> target stress [Pa]
        self.caps: dict[int, float | None] = {}  # wall -> cap given by the user (None: auto)
        self.groups: dict[int, int] = {}
        self._sent: dict[int, dict] = {}         # what the World was last told, per wall
        self._kn = None
        self.world.enable_servo()
        self.walls = sorted(specimen.walls.values())
        if self.world.n == 0:
            raise ValueError("servo: add the particles before the servo (its gain needs them)")
        self.refresh()

    # ------------------------------------------------------------------ set-up
    def control(self, walls, stress: float, group: bool = False, cap: float | None = None):
        """Hold ``walls`` at ``stress`` [Pa, compression positive]; with ``group``
        they move together by their summed force.  ``cap``: speed limit [m/s]."""
        walls = _as_list(walls)
        if not stress >= 0.0:
            raise ValueError(f"servo target stress must be >= 0 (compression), got {stress}")
        for k in walls:
            if k not in self.walls:
                raise ValueError(f"servo: wall {k} is not a wall of this specimen")
            self.targets[k] = float(stress)
            self.caps[k] = cap
            self.groups[k] = walls[0] if group else k
        self.refresh()

    def set_target(self, walls, stress: float):
        """Change the target of controlled walls (e.g. cyclic loading)."""
        for k in _as_list(walls):
            if k not in self.targets:
                raise ValueError(f"servo: wall {k} is not under control")
            self.targets[k] = float(stress)
        self.refresh()

    def release(self, walls, velocity=None, radial_velocity=None):
        """Stop controlling ``walls``: they keep being measured and move at the
        given velocity (default: at rest)."""
        w = self.world
        for k in _as_list(walls):
            self.targets.pop(k, None)
            self.caps.pop(k, None)
            self.groups.pop(k, None)
            w.set_servo(k, "measure")
            self._sent.get(k, {})["mode"] = "measure"
            w.set_wall_velocity(k, np.zeros(w.dim) if velocity is None else velocity,
                                0.0 if radial_velocity is None else radial_velocity)
        self.refresh()

    @property
    def controlled(self) -> list[int]:
        return sorted(self.targets)

    # ------------------------------------------------------------------ refresh
    def update_particles(self):
        """Re-read what the gains and caps depend on (wall contact stiffness, mean
        diameter, density); call it after the particles change (radius expansion)."""
        w = self.world
        mats = np.unique(w.materials_of)
        r = w.radii
        tab = pair_table(w.materials)
        m = float(np.mean(w.masses))
        dt = w.dt or (w.dt_user or w.dt_safety * w.critical_timestep())
        self._kn = {}
        for k in self.walls:
            mw = np.full(len(mats), w.wall_specs[k]["material"])
            kn, _ = contact_stiffness_np(tab, mats, mw, np.full(len(mats), float(r.mean())),
                                         np.zeros(len(mats)))
            # a contact dashpot c = 2 zeta sqrt(m kn) answers a wall moving at u with
            # c u at once: per step the force changes by (kn dt + c) u, not kn u dt
            # (eq. 10); counting it keeps the loop gain at alpha (else alpha c / (kn dt))
            zeta = tab[mats, mw, C_ZETA]
            kn_eff = kn + 2.0 * zeta * np.sqrt(m * kn) / dt
            self._kn[k] = float(np.max(kn_eff))   # the stiffest: the smallest, safest gain
        # clumps: equivalent diameters and the density of their volumes (a pebble's
        # mass entry is its clump's)
        self._d_mean, self._density = grain_scales(w)

    def wall_stiffness(self, wall: int) -> float:
        """kn^(w) of eq. 10-14: the stiffest particle-wall contact of this wall
        (contact stiffness at the mean radius in modulus mode), plus its dashpot
        over the time step."""
        if self._kn is None:
            self.update_particles()
        return self._kn[wall]

    def refresh(self):
        """Target forces (and auto caps) from the current specimen areas; call it
        every few tens of steps while the shape changes.  Sends only what changed."""
        w = self.world
        if self._kn is None:
            self.update_particles()
        lengths = self.specimen.lengths()
        areas = self.specimen.areas(lengths)
        scale = self._stress_scale()
        for k in self.walls:
            want = {"mode": "measure"}
            # the force sum's range: the target force, or at least the force of one
            # contact at an overlap of 1e-3 d (so a wall without target measures too)
            force_scale = max(max(self.targets.get(k, 0.0), scale) * areas[k],
                              1e-3 * self._kn[k] * self._d_mean)
            sent = self._sent.get(k, {})
            # the force resolution only follows large changes of the force scale
            q_old = sent.get("quantum")
            if q_old is None or not 0.5 < force_scale / (q_old * 2.0**FIXED_POINT_BITS) < 2.0:
                want["quantum"] = force_scale / 2.0**FIXED_POINT_BITS
            if k in self.targets:
                cap = self.caps[k]
                if cap is None:
                    cap = self.quasi_static_speed(k, lengths)
                want.update(mode="control", target_force=self.targets[k] * areas[k],
                            gain=self.alpha / self._kn[k], cap=cap, group=self.groups[k],
                            feed_rate=self._feed_rate())
            change = {key: val for key, val in want.items() if sent.get(key) != val}
            if change:
                w.set_servo(k, **change)
                sent.update(change)
                self._sent[k] = sent

    def set_feed_forward(self, steps: float | None):
        """Feed-forward of the wall velocity averaged over ``steps`` steps (module
        doc); None or 0: the plain proportional law of seed 001 eq. 9-14."""
        self.feed_forward_steps = _feed_forward_steps(steps)
        self.refresh()

    def _feed_rate(self) -> float:
        return 0.0 if self.feed_forward_steps is None else 1.0 / self.feed_forward_steps

    def _stress_scale(self) -> float:
        if self.stress_scale is not None:
            return float(self.stress_scale)
        return max(self.targets.values(), default=0.0)

    def quasi_static_speed(self, wall: int, lengths=None) -> float:
        """The default speed cap of ``wall``: u_max = L I_max sqrt(p / rho) / d
        (module doc)."""
        lengths = self.specimen.lengths() if lengths is None else lengths
        return self._quasi_static_rate() * self._length_along(wall, lengths)

    def _quasi_static_rate(self) -> float:
        """u_max / L = I_max sqrt(p / rho) / d (seed 003's inertial number)."""
        p = self._stress_scale()
        if not p > 0:
            raise ValueError("servo: every target is zero; give a cap [m/s] or a stress_scale")
        return self.max_inertial_number * math.sqrt(p / self._density) / self._d_mean

    def speed_for_strain_rate(self, wall: int, rate: float, lengths=None) -> float:
        """The speed [m/s] at which ``wall`` strains the specimen at ``rate`` [1/s]
        along its axis, sharing it with the opposite wall (a box's pair, each at
        ``rate L / 2``; a cylinder's lateral wall: radially at ``rate R``)."""
        lengths = self.specimen.lengths() if lengths is None else lengths
        return 0.5 * float(rate) * self._length_along(wall, lengths)

    def _length_along(self, wall: int, lengths) -> float:
        a = self.specimen.axis_of(wall)
        if a is None:    # a cylinder's lateral wall: its diameter
            return 2.0 * float(lengths[0])
        if self.specimen.kind == "cylinder":
            return float(lengths[1])
        return float(lengths[a])

    # ------------------------------------------------------------------ reading
    def forces(self) -> np.ndarray:
        """Normal force on every wall in the last step [N] (indexed by wall id)."""
        return self.world.servo_forces()[0]

    def stresses(self, forces=None, areas=None) -> np.ndarray:
        """Stress on every specimen wall [Pa] (seed 001 eq. 4-5: sum of the
        particle forces over the wall's area), indexed by wall id."""
        f = self.forces() if forces is None else forces
        a = self.specimen.areas() if areas is None else areas
        out = np.zeros(len(f))
        on = a[: len(f)] > 0
        out[on] = f[on] / a[: len(f)][on]
        return out

    def stress(self, walls, forces=None, areas=None) -> float:
        """Stress of a group of walls: their summed force over their summed area."""
        walls = _as_list(walls)
        f = self.forces() if forces is None else forces
        a = self.specimen.areas() if areas is None else areas
        return float(np.sum(f[walls]) / np.sum(a[walls]))

    def deviation(self, walls=None, forces=None, areas=None) -> float:
        """Largest relative error |sigma - sigma_t| / sigma_t of controlled walls."""
        walls = self.controlled if walls is None else _as_list(walls)
        s = self.stresses(forces, areas)
        errs = [abs(s[k] - self.targets[k]) / self.targets[k] for k in walls if self.targets[k] > 0]
        return max(errs, default=0.0)


def _feed_forward_steps(steps):
    if steps is None or steps == 0:
        return None
    if not steps > 1:
        raise ValueError(f"servo feed_forward_steps must be > 1 (or None: off), got {steps}")
    return float(steps)


def _as_list(walls) -> list[int]:
    if isinstance(walls, (int, np.integer)):
        return [int(walls)]
    return [int(k) for k in walls]
