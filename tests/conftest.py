"""Fixtures shared by the test modules."""

import sys
import warnings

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
