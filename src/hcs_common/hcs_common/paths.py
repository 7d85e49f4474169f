"""Where hcs finds its configuration: the repo's config/ folder.

HCS_CONFIG_DIR (set by scripts/env.sh) wins; otherwise the folder is found by
walking up from this file (the workspace is built with --symlink-install, so the
package runs from src/ and config/ is two levels above it).
"""
from __future__ import annotations

import os
from pathlib import Path

DBC_FILE_NAME = 'hcs.dbc'


def config_dir() -> Path:
    env = os.environ.get('HCS_CONFIG_DIR')
    if env:
        return Path(env)
    for parent in Path(__file__).resolve().parents:
        cand = parent / 'config'
        if (cand / DBC_FILE_NAME).is_file():
            return cand
    raise FileNotFoundError(
        'hcs config/ folder not found: set HCS_CONFIG_DIR (scripts/env.sh does)')


def dbc_path() -> Path:
    return config_dir() / DBC_FILE_NAME


def fastdds_profile() -> Path:
    """The Fast DDS participant profile of every ROS process here (UDP on 127.0.0.1,
    no shared memory; why: the file's comment)."""
    return config_dir() / 'fastdds_localhost.xml'


def scenarios_dir() -> Path:
    return config_dir() / 'scenarios'


def scenario_names() -> list[str]:
    return sorted(p.stem for p in scenarios_dir().glob('*.yaml'))


def scenario_path(name_or_path: str | os.PathLike) -> Path:
    """A scenario name (config/scenarios/NAME.yaml) or a path to a YAML file."""
    p = Path(name_or_path)
    if p.suffix in ('.yaml', '.yml') or p.is_file():
        if not p.is_file():
            raise FileNotFoundError(f'scenario file not found: {p}')
        return p
    cand = scenarios_dir() / f'{name_or_path}.yaml'
    if not cand.is_file():
        raise FileNotFoundError(
            f"unknown scenario '{name_or_path}'; valid names: {', '.join(scenario_names())}")
    return cand
