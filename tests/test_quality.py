"""Lint and format are part of the test suite (ruff)."""

import shutil
import subprocess
import sys

import pytest


def _ruff(*args, cwd):
    exe = shutil.which("ruff")
    cmd = [exe, *args] if exe else [sys.executable, "-m", "ruff", *args]
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)


@pytest.mark.parametrize("args", [("check", "."), ("format", "--check", ".")])
def test_ruff_clean(args, repo_root):
    proc = _ruff(*args, cwd=repo_root)
    assert proc.returncode == 0, proc.stdout + proc.stderr
