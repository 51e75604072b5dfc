"""Fixtures shared by the test modules."""

import os
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from tmem import experiment
from tmem.study import close_engine


@pytest.fixture(autouse=True, scope="module")
def one_engine_at_a_time():
    """A module's last study engine is freed when the module is done: an engine built
    while another is alive cannot start a fresh Taichi program, and so misses the kernel
    cache (tmem.solve.runtime.init_taichi)."""
    yield
    close_engine()


@pytest.fixture
def refused(capsys, monkeypatch):
    """``refused(args)``: ``python -m tmem.experiment ARGS`` in this process (a command
    costs seconds of imports), which must be refused by the check before Hydra starts a
    job (a job would run here); returns its exit status and what it printed."""
    monkeypatch.setattr(experiment, "main", lambda: pytest.fail("the check let it pass"))
    monkeypatch.setattr(sys, "argv", list(sys.argv))
    monkeypatch.setattr(warnings, "showwarning", warnings.showwarning)

    def run_refused(args):
        with pytest.raises(SystemExit) as stop:
            experiment.cli(args)
        out = capsys.readouterr()
        assert "Traceback" not in out.out + out.err
        return stop.value.code, out

    return run_refused


@pytest.fixture
def read_only():
    """``read_only(path)``: ``path`` (a directory) seen read-only, as on a read-only file
    system or a share without write access: a read-only bind mount of it for root (who
    may write anywhere else), its write bits removed otherwise; skipped where neither
    can be made. Returns the read-only path."""
    made = []

    def make(path):
        path = Path(path)
        if os.geteuid() != 0:
            for p in [path, *path.rglob("*")]:
                p.chmod(p.stat().st_mode & ~0o222)
            made.append(("chmod", path))
            return path
        view = path.parent / f"{path.name}.read_only"
        view.mkdir()
        mount = ["mount", "--bind", str(path), str(view)]
        ro = ["mount", "-o", "remount,ro,bind", str(view)]
        if subprocess.run(mount, capture_output=True).returncode != 0:
            view.rmdir()
            pytest.skip("no read-only bind mount here")
        made.append(("mount", view))
        if subprocess.run(ro, capture_output=True).returncode != 0:
            pytest.skip("no read-only bind mount here")
        return view

    yield make
    for how, path in made:
        if how == "mount":
            subprocess.run(["umount", str(path)], check=True)
        else:
            for p in [path, *path.rglob("*")]:
                p.chmod(p.stat().st_mode | 0o200)
