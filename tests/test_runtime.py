"""Taichi's offline kernel cache: shared by concurrent processes (the suite runs on every
core), and keyed by an engine's own shape, whatever the process built before it
(tmem.solve.runtime.init_taichi)."""

import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

#: A stand-in for an engine: fields of its own size and a kernel that reads them.
#: argv: "engine" (init_taichi(engine=...)) or "plain", then the sizes to build in turn.
SCRIPT = """
import sys
import taichi as ti
from tmem.solve.runtime import init_taichi, release

@ti.data_oriented
class Tiny:
    def __init__(self, n, as_engine):
        init_taichi(engine=self) if as_engine else init_taichi()
        self.x = ti.field(ti.f64, shape=n)

    @ti.kernel
    def fill(self) -> ti.f64:
        total = 0.0
        for i in self.x:
            self.x[i] = 0.5 * i
            total += self.x[i]
        return total

for n in map(int, sys.argv[2:]):
    tiny = Tiny(n, sys.argv[1] == "engine")
    assert tiny.fill() == 0.25 * n * (n - 1)
    release(tiny)
"""


def run(cache, *args):
    """The script in a file (Taichi reads a kernel's source) with its own kernel cache."""
    script = cache.parent / "tiny_engine.py"
    script.write_text(SCRIPT)
    env = {**os.environ, "TI_OFFLINE_CACHE_FILE_PATH": str(cache)}
    return subprocess.run([sys.executable, str(script), *args], env=env, capture_output=True,
                          text=True, timeout=300)  # fmt: skip


def kernels(cache):
    """The cached kernels' files and when each was last written."""
    return {p.name: p.stat().st_mtime_ns for p in cache.rglob("*.tic")}


def test_two_processes_share_the_kernel_cache(tmp_path):
    """Two processes compiling the same kernels into one cache at once both finish, and a
    third loads every kernel from it (writes none)."""
    cache = tmp_path / "cache"
    with ThreadPoolExecutor(2) as pool:
        procs = list(pool.map(lambda _: run(cache, "engine", "7", "9"), range(2)))
    assert all(p.returncode == 0 for p in procs), [p.stderr for p in procs]
    written = kernels(cache)
    assert written
    assert run(cache, "engine", "7", "9").returncode == 0
    assert kernels(cache) == written


def test_an_engine_finds_its_kernels_whatever_was_built_before(tmp_path):
    """Built second in one process, an engine's kernels serve a process that builds it
    first: a fresh Taichi program per engine. Without it (``plain``) the field ids, and
    so the cache keys, depend on what came before, and the kernels compile again."""
    for mode, compiled_again in (("engine", False), ("plain", True)):
        cache = tmp_path / mode
        assert run(cache, mode, "3", "5").returncode == 0
        before = kernels(cache)
        proc = run(cache, mode, "5")
        assert proc.returncode == 0, proc.stderr
        assert (kernels(cache) != before) == compiled_again, mode
