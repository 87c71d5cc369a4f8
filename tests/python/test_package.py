#!/usr/bin/env python3
"""Installs the Python client (clients/python) into a fresh venv, offline, and runs test_installed.py
with that venv's python against a live tensegrityd: what a user gets from pip install.

The venv is Debian's (/usr/bin/python3 -m venv --system-site-packages) so that python3-setuptools,
python3-wheel, python3-pandas and python3-matplotlib (.ci/install-deps) serve the build and the extras
without a package index.

Usage: test_package.py PATH_OF_TENSEGRITYD
"""
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile

REPO = pathlib.Path(__file__).resolve().parents[2]
PYTHON = "/usr/bin/python3"


def main():
    tensegrityd = os.path.abspath(sys.argv[1])
    folder = tempfile.mkdtemp(prefix="tensegrity-venv.")
    try:
        venv = os.path.join(folder, "venv")
        subprocess.run([PYTHON, "-m", "venv", "--system-site-packages", venv], check=True)
        python = os.path.join(venv, "bin", "python")
        # A copy of the package's folder: the build writes build/ and *.egg-info next to its sources.
        source = os.path.join(folder, "python")
        shutil.copytree(REPO / "clients" / "python", source,
                        ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"))
        subprocess.run([python, "-m", "pip", "install", "--quiet", "--no-build-isolation", "--no-index", source],
                       check=True)
        environment = dict(os.environ, MPLBACKEND="Agg", PYTHONDONTWRITEBYTECODE="1")
        environment.pop("PYTHONPATH", None)
        # Run from the venv's folder so that nothing of the source tree is importable.
        return subprocess.run([python, str(REPO / "tests" / "python" / "test_installed.py"), tensegrityd],
                              cwd=folder, env=environment).returncode
    finally:
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
