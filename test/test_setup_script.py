"""setup.sh fails early, with a clear message, on a machine it cannot build on,
and a second run with nothing changed does no work."""
from __future__ import annotations

import os
import shutil
import subprocess
import time

from hcs_sim_tools.graph import repo_root

SETUP = str(repo_root() / 'scripts' / 'setup.sh')


def fake_bin(tmp_path, names):
    bindir = tmp_path / 'bin'
    bindir.mkdir()
    for name in names:
        target = shutil.which(name)
        assert target, name
        (bindir / name).symlink_to(target)
    return bindir


def test_too_old_python_is_refused(tmp_path):
    fake = tmp_path / 'python3.10'
    fake.write_text('#!/bin/sh\ncase "$1" in -V) echo "Python 3.10.12";; *) exit 1;; esac\n')
    fake.chmod(0o755)
    r = subprocess.run([SETUP], env={**os.environ, 'PYTHON': str(fake)}, capture_output=True, text=True)
    assert r.returncode == 1
    assert 'Python 3.10.12 is too old' in r.stderr and '>= 3.11' in r.stderr


def test_missing_cmake_is_refused(tmp_path):
    bindir = fake_bin(tmp_path, ['dirname', 'python3', 'gcc', 'g++'])
    r = subprocess.run(['/bin/bash', SETUP], env={'PATH': str(bindir), 'HOME': str(tmp_path)},
                       capture_output=True, text=True)
    assert r.returncode == 1 and 'cmake is missing' in r.stderr


def test_missing_compiler_is_refused(tmp_path):
    bindir = fake_bin(tmp_path, ['dirname', 'python3', 'cmake'])
    r = subprocess.run(['/bin/bash', SETUP], env={'PATH': str(bindir), 'HOME': str(tmp_path)},
                       capture_output=True, text=True)
    assert r.returncode == 1 and 'gcc/g++ are missing' in r.stderr


def test_second_run_is_a_no_op():
    t0 = time.monotonic()
    r = subprocess.run([SETUP], capture_output=True, text=True)
    elapsed = time.monotonic() - t0
    assert r.returncode == 0, r.stderr
    assert 'installing' not in r.stdout and 'building' not in r.stdout
    print(f'second setup run: {elapsed:.2f} s')
