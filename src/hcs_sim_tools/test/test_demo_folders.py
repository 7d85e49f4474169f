"""The demo's output folders (ROS-free): one new folder per run, runs/latest the
newest, an earlier run never deleted or overwritten."""
from __future__ import annotations

import argparse
import os
import time

import pytest

from hcs_sim_tools import demo


def test_each_run_gets_a_new_folder_and_latest_follows(tmp_path):
    first = demo.new_run_folder(tmp_path)
    (first / 'run.mcap').write_bytes(b'first')
    second = demo.new_run_folder(tmp_path)      # the same second: a suffix, not the same folder
    assert second != first and second.parent == first.parent == tmp_path
    assert (tmp_path / 'latest').is_symlink() and (tmp_path / 'latest').resolve() == second
    assert os.readlink(tmp_path / 'latest') == second.name      # relative: the tree can move
    assert (first / 'run.mcap').read_bytes() == b'first'


def test_a_latest_folder_of_an_earlier_layout_is_kept(tmp_path):
    old = tmp_path / 'latest'
    old.mkdir()
    (old / 'run.mcap').write_bytes(b'old run')
    t = time.mktime((2026, 1, 2, 3, 4, 5, 0, 0, -1))
    os.utime(old, (t, t))
    new = demo.new_run_folder(tmp_path)
    assert (tmp_path / 'latest').resolve() == new
    kept = [p for p in tmp_path.iterdir() if p.name.endswith('-earlier')]
    assert len(kept) == 1 and (kept[0] / 'run.mcap').read_bytes() == b'old run'


def test_out_refuses_a_folder_holding_a_run(tmp_path, capsys):
    args = argparse.Namespace(out=str(tmp_path), runs='runs')
    assert demo.out_folder(args) == tmp_path                    # empty: fine
    (tmp_path / 'run_1.mcap').write_bytes(b'x')                 # a split recording counts too
    with pytest.raises(SystemExit) as exc:
        demo.out_folder(args)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert f'--out {tmp_path} already holds a run (run_1.mcap)' in err
    assert (tmp_path / 'run_1.mcap').read_bytes() == b'x'
