"""The package installs like any other: a wheel carries the configs, and tmem installed
from it composes them from any working directory (no kernel compile)."""

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_wheel_carries_conf_and_composes_from_anywhere(tmp_path):
    # From a copy of what the build reads (setuptools writes build/ beside the sources);
    # the test extra installs the build backend, so the wheel builds without a download.
    source = tmp_path / "source"
    for name in ("pyproject.toml", "README.md"):
        (source / name).parent.mkdir(exist_ok=True)
        shutil.copy(ROOT / name, source / name)
    for name in ("conf", "tmem"):
        shutil.copytree(ROOT / name, source / name, ignore=shutil.ignore_patterns("__pycache__"))
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
         "-w", str(tmp_path / "dist"), str(source)],
        check=True, cwd=tmp_path, timeout=120,
    )  # fmt: skip
    (wheel,) = (tmp_path / "dist").glob("tmem-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    conf = {f"tmem/{p.relative_to(ROOT).as_posix()}": p for p in ROOT.glob("conf/**/*")}
    code = {p.relative_to(ROOT).as_posix(): p for p in ROOT.glob("tmem/**/*.py")}
    sources = {**conf, **code}
    missing = sorted(n for n, p in sources.items() if p.is_file() and n not in names)
    assert not missing, f"not in the wheel: {missing}"

    target = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target),
         str(wheel)],
        check=True, timeout=120,
    )  # fmt: skip
    work = tmp_path / "elsewhere"
    work.mkdir()
    probe = (
        "import tmem; cfg = tmem.load_config(['speed_kmh=250']);"
        "print(tmem.__file__); print(tmem.CONFIG_DIR); print(cfg.speed_kmh, cfg.track.pad.k)"
    )
    env = {**os.environ, "PYTHONPATH": str(target)}
    out = subprocess.run(
        [sys.executable, "-c", probe], cwd=work, env=env, capture_output=True, text=True,
        timeout=120,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    module, config_dir, values = out.stdout.splitlines()
    assert Path(module).is_relative_to(target) and Path(config_dir) == target / "tmem" / "conf"
    assert values == "250.0 60000000.0"
