"""Shared helpers: the `gsl` command-line binary the Python results are compared with."""

import json
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def gsl_binary() -> str:
    """`$GSL_BIN`, else the workspace's release or debug build (`cargo test --workspace`, run
    first by scripts/test.sh, builds target/debug/gsl)."""
    if os.environ.get("GSL_BIN"):
        return os.environ["GSL_BIN"]
    for profile in ("release", "debug"):
        path = ROOT / "target" / profile / "gsl"
        if path.exists():
            return str(path)
    raise RuntimeError("no gsl binary: run `cargo build -p gsl` first or set GSL_BIN")


@pytest.fixture(scope="session")
def gsl_cli():
    binary = gsl_binary()

    def run(*args: str) -> dict:
        out = subprocess.run([binary, *args], check=True, capture_output=True, text=True)
        return json.loads(out.stdout)

    return run
