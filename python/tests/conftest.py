"""Shared fixtures: the repository root and the CLI binary the Python results
are compared with."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def cli() -> str:
    """The `objsearch` binary: $OBJSEARCH_CLI, else the newer one built in
    target/, else built now with cargo."""
    env = os.environ.get("OBJSEARCH_CLI")
    if env:
        return env
    built = [ROOT / "target" / p / "objsearch" for p in ("release", "debug")]
    built = [p for p in built if p.exists()]
    if built:
        return str(max(built, key=lambda p: p.stat().st_mtime))
    cargo = shutil.which("cargo")
    assert cargo, "no objsearch binary in target/ and no cargo to build one (set OBJSEARCH_CLI)"
    subprocess.run([cargo, "build", "-q", "-p", "objsearch-sim", "--bin", "objsearch"], cwd=ROOT, check=True)
    return str(ROOT / "target" / "debug" / "objsearch")


@pytest.fixture(scope="session")
def fixture_map(root) -> str:
    """A ROS map the project draws itself (tests/fixtures/maps/)."""
    return str(root / "tests" / "fixtures" / "maps" / "trinary-p5" / "map.yaml")
