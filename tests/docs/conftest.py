"""The docs site, built once per test session by ``scripts/docs.sh`` (warnings are errors; the gallery runs)."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"


@pytest.fixture(scope="session")
def site(tmp_path_factory) -> Path:
    """The built HTML site: ``bash scripts/docs.sh OUT`` must succeed with zero warnings."""
    out = tmp_path_factory.mktemp("site") / "html"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.run(["bash", str(ROOT / "scripts" / "docs.sh"), str(out)], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=1200)
    if proc.returncode != 0:
        pytest.fail(f"scripts/docs.sh failed (exit {proc.returncode}):\n{proc.stdout[-4000:]}\n{proc.stderr[-8000:]}")
    # sphinx -W --keep-going: any warning makes the build (and so this fixture) fail
    return out


def chromium_or_skip() -> str:
    """Debian's Chromium (scripts/test.sh installs it as root); missing: a skip, but a failure under CI=true."""
    if Path(CHROMIUM).is_file():
        return CHROMIUM
    msg = "Chromium not found (apt-get install chromium; scripts/test.sh does it when run as root)"
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(msg)
    pytest.skip(msg)
