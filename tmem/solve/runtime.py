"""Taichi runtime: initialised once per process for the chosen arch and precision."""

import os

import taichi as ti

from tmem.errors import TmemError

_STATE = {"key": None}


def init_taichi(arch: str = "cpu", precision: str = "f64") -> None:
    """Initialise Taichi once per ``(arch, precision)`` with every CPU core available
    (each engine picks its thread count); a change resets Taichi, which invalidates the
    engines built before it.

    ``fast_math`` is off: with it, LLVM may reassociate and contract (FMA) a kernel's
    arithmetic differently in the serial (``solver.threads=1``) and the parallel code it
    generates, and a realisation then differs by 1e-14-1e-12 relative between thread
    counts; without it every thread count gives the same bits (``tests/test_batched.py``).

    ``cfg_optimization`` is off: Taichi's store-to-load forwarding and dead-store passes
    were half of an engine's compile time and grow faster than the kernel (20 s against
    38 s at 16 lanes, f64; 44 s against 93 s at 32, f32), and the steps they compile
    were no faster (docs/architecture.md). The arithmetic is the same: the same bits.
    """
    key = (arch, precision)
    if _STATE["key"] == key:
        return
    if _STATE["key"] is not None:
        ti.reset()
    fp = {"f64": ti.f64, "f32": ti.f32}[precision]
    try:
        ti.init(
            arch=getattr(ti, arch),
            default_fp=fp,
            cpu_max_num_threads=os.cpu_count() or 1,
            fast_math=False,
            cfg_optimization=False,
            log_level=ti.WARN,
        )
    except Exception as err:  # no such device: say so in one line
        raise TmemError(f"solver.arch={arch!r}: Taichi could not start it ({err})") from None
    if arch != "cpu" and ti.lang.impl.current_cfg().arch == ti.cpu:
        raise TmemError(f"solver.arch={arch!r}: not available here (Taichi fell back to cpu)")
    _STATE["key"] = key
