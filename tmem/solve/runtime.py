"""Taichi runtime: initialised once per process for the chosen arch and precision, and
started afresh for an engine when no other engine is alive."""

import contextlib
import gc
import io
import os
import weakref

import taichi as ti

from tmem.errors import TmemError

_STATE = {"key": None}
#: The engines whose fields live in the current Taichi program (see init_taichi).
_ENGINES: weakref.WeakSet = weakref.WeakSet()


def init_taichi(arch: str = "cpu", precision: str = "f64", engine=None) -> None:
    """Initialise Taichi once per ``(arch, precision)`` with every CPU core available
    (each engine picks its thread count); a change resets Taichi, which invalidates the
    engines built before it.

    ``engine``: an engine about to allocate its fields. When no engine built before is
    alive, Taichi starts a new program for it (about 0.5 s). Taichi keys its offline
    kernel cache on the ids of the fields a kernel reads, and those ids count every field
    made in the program so far: in a fresh program an engine's kernels get the same key
    in any process that builds that shape, whatever was built before it, so the disk
    cache serves every engine of a shape compiled once (a sweep over speeds rerun, the
    test suite's engines) instead of only the same sequence of engines.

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
    if engine is not None and _STATE["key"] is not None:
        gc.collect()  # engines dropped without close() but not yet collected
        if not _ENGINES:
            _STATE["key"] = None  # start afresh below
    if _STATE["key"] != key:
        _start(arch, precision)
        _STATE["key"] = key
    if engine is not None:
        _ENGINES.add(engine)


def release(engine) -> None:
    """``engine`` no longer holds fields (closed)."""
    _ENGINES.discard(engine)


def _start(arch: str, precision: str) -> None:
    """A new Taichi program (``ti.init`` resets the one before)."""
    fp = {"f64": ti.f64, "f32": ti.f32}[precision]
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # "[Taichi] Starting on arch=x64"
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
