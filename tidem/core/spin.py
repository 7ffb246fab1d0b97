"""Keep idle CPU cores awake while the CPU backend runs.

Taichi's CPU thread pool parks its workers on a condition variable between
parallel loops.  On virtual machines an idle vCPU halts, and waking it costs a
few hundred microseconds: more than a whole DEM step of a 10k-particle bed.  MPI
codes (LIGGGHTS, LAMMPS) and OpenMP runtimes avoid this by busy-waiting.  tidem
gets the same effect with one helper process per core at the SCHED_IDLE policy:
it runs only when a core has nothing else to do, and a core running it is awake
when a worker needs it.  A virtual machine is still charged for the spinning, which
slows long loops, so only small worlds (short loops, where waking dominates) spin.

The helper spins only between :func:`spin_on` and :func:`spin_off` (World.run),
blocks otherwise, and exits with its parent.  ``TIDEM_SPIN=0`` turns it off.
"""
import atexit
import os
import subprocess
import sys

_SPINNER = r"""
import os, select, sys
try:
    os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
except (AttributeError, OSError):
    sys.exit(0)
fd = sys.stdin.fileno()
spinning = False
while True:
    if spinning:
        for _ in range(500):
            os.sched_yield()
        ready = select.select([fd], [], [], 0)[0]
    else:
        ready = [fd]
    if ready:
        b = os.read(fd, 1)
        if not b:
            break
        spinning = b == b"1"
"""

_procs: list = []

# Measured on 2 cores: at 10k particles spinning gives 1.6x, at 50k it costs 15 %
# (a busy vCPU is charged even at SCHED_IDLE), so worlds above this size do not spin.
MAX_PARTICLES = 20000


def enabled() -> bool:
    return os.environ.get("TIDEM_SPIN", "1") != "0" and hasattr(os, "SCHED_IDLE")


def _start(count: int):
    for _ in range(count):
        try:
            p = subprocess.Popen([sys.executable, "-c", _SPINNER], stdin=subprocess.PIPE,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        except OSError:
            return
        _procs.append(p)
    atexit.register(_stop_all)


def _send(b: bytes):
    for p in list(_procs):
        try:
            p.stdin.write(b)
            p.stdin.flush()
        except (BrokenPipeError, OSError):
            _procs.remove(p)


def spin_on(threads: int):
    """Spin on ``threads`` cores (started once per process, reused)."""
    if not enabled() or threads < 2:
        return
    if not _procs:
        _start(threads)
    _send(b"1")


def spin_off():
    if _procs:
        _send(b"0")


def _stop_all():
    for p in _procs:
        try:
            p.stdin.close()
            p.wait(timeout=1)
        except Exception:  # noqa: BLE001 - best effort at exit
            p.kill()
    _procs.clear()
