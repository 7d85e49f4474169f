"""The executables of the install prefix (`install/lib/PKG/EXE`), what `hcs run`
starts (ROS-free)."""
from __future__ import annotations

import os
from pathlib import Path

from hcs_cli.errors import Usage


def prefixes() -> list[Path]:
    """Install prefixes on AMENT_PREFIX_PATH holding a lib/ folder, then $HCS_ROOT/install."""
    out = []
    for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if p and (Path(p) / 'share' / 'ament_index').is_dir() and (Path(p) / 'lib').is_dir():
            out.append(Path(p))
    root = os.environ.get('HCS_ROOT')
    if root and (Path(root) / 'install' / 'lib').is_dir() and Path(root) / 'install' not in out:
        out.append(Path(root) / 'install')
    return out


def _is_exe(p: Path) -> bool:
    return p.is_file() and os.access(p, os.X_OK)


def packages() -> dict[str, list[str]]:
    """{package: sorted executable names} over every prefix (an ament package with
    executables under lib/<package>/)."""
    found: dict[str, set[str]] = {}
    for prefix in prefixes():
        index = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
        names = {f.name for f in index.iterdir()} if index.is_dir() else set()
        for pkg in sorted(names):
            d = prefix / 'lib' / pkg
            if d.is_dir():
                exes = {f.name for f in d.iterdir() if _is_exe(f) and not f.name.startswith('.')}
                if exes:
                    found.setdefault(pkg, set()).update(exes)
    return {k: sorted(v) for k, v in sorted(found.items())}


def find(package: str, executable: str) -> Path:
    """Path of PKG's executable EXE; Usage (one line naming the valid ones) otherwise."""
    pkgs = packages()
    if package not in pkgs:
        raise Usage(f"unknown package '{package}'; packages with executables: {', '.join(pkgs)}")
    if executable not in pkgs[package]:
        raise Usage(f"package '{package}' has no executable '{executable}'; "
                    f"executables: {', '.join(pkgs[package])}")
    for prefix in prefixes():
        p = prefix / 'lib' / package / executable
        if _is_exe(p):
            return p
    raise Usage(f"executable '{executable}' of '{package}' vanished")
