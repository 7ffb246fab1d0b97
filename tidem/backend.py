"""One Taichi runtime per process: architecture, precision and seed.

Taichi allows a single ``ti.init`` per process (a second one would destroy every
field already built), so every World goes through :func:`init`.  The arch comes
from, in order: the explicit argument, the ``TIDEM_ARCH`` variable, ``auto``.
"""
from __future__ import annotations

import os
import random

import numpy as np

ARCHES = ("cpu", "gpu", "auto")
PRECISIONS = ("f64", "f32")

_state: dict = {"initialised": False, "arch": None, "seed": 0, "threads": None}


class BackendError(RuntimeError):
    """The Taichi runtime cannot be set up as asked."""


def _taichi():
    import taichi as ti  # imported lazily: pure-numpy parts of tidem never need it

    return ti


def init(arch: str | None = None, seed: int | None = None, threads: int | None = None,
         offline_cache: bool = True, debug: bool = False) -> str:
    """Initialise Taichi once; later calls only check compatibility and reseed.

    Returns the arch actually in use ("cpu" or "gpu").  Precision is a property of
    each World (its fields' dtype), so the runtime default float is always f64.
    """
    ti = _taichi()
    requested = (arch or os.environ.get("TIDEM_ARCH") or "auto").lower()
    if requested not in ARCHES:
        raise BackendError(f"arch {requested!r} is not one of {', '.join(ARCHES)}")
    if seed is not None:
        set_seed(seed)
    if _state["initialised"]:
        current = _state["arch"]
        if requested not in ("auto", current):
            raise BackendError(
                f"Taichi is already running on {current}; arch {requested!r} needs a new process")
        return current
    # Taichi's default 100 MB cache evicts the lab and contact-law variants of the step
    # kernel, so warm runs recompiled; 1 GiB keeps a full test run's kernels.
    kwargs = dict(default_fp=ti.f64, default_ip=ti.i32, offline_cache=offline_cache,
                  offline_cache_max_size_of_files=1 << 30,
                  random_seed=int(_state["seed"]), debug=debug, log_level=ti.WARN)
    if threads is None and os.environ.get("TIDEM_THREADS"):
        threads = int(os.environ["TIDEM_THREADS"])
    if threads:
        kwargs["cpu_max_num_threads"] = int(threads)
    if requested == "cpu":
        ti.init(arch=ti.cpu, **kwargs)
        used = "cpu"
    elif requested == "gpu" or _cuda_present():
        if not _cuda_present():
            raise BackendError("arch 'gpu' requested but no CUDA driver is available here")
        ti.init(arch=ti.cuda, **kwargs)
        used = "gpu"
    else:
        # auto without a CUDA driver: the CPU (probing other GPU backends can crash)
        ti.init(arch=ti.cpu, **kwargs)
        used = "cpu"
    _state.update(initialised=True, arch=used, threads=threads)
    return used


def _cuda_present() -> bool:
    import ctypes

    for name in ("libcuda.so.1", "libcuda.so"):
        try:
            ctypes.CDLL(name)
            return True
        except OSError:
            continue
    return False


def arch() -> str:
    """The arch in use, initialising with defaults if needed."""
    if not _state["initialised"]:
        init()
    return _state["arch"]


def set_seed(seed: int) -> None:
    """Seed every generator tidem draws from (numpy, random); Taichi's at init."""
    _state["seed"] = int(seed)
    np.random.seed(int(seed) % (2**32))
    random.seed(int(seed))


def rng(seed: int | None = None) -> np.random.Generator:
    """A numpy Generator: from ``seed`` if given, else from the process seed."""
    return np.random.default_rng(_state["seed"] if seed is None else seed)


def dtype_of(precision: str):
    ti = _taichi()
    if precision not in PRECISIONS:
        raise BackendError(f"precision {precision!r} is not one of {', '.join(PRECISIONS)}")
    return ti.f64 if precision == "f64" else ti.f32


def info() -> dict:
    """Versions and arch, for ``tidem info``."""
    ti = _taichi()
    from . import __version__

    return {"tidem": __version__, "taichi": ".".join(map(str, ti.__version__)),
            "arch": arch(), "threads": _state["threads"] or os.cpu_count(),
            "numpy": np.__version__}
