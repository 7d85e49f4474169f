"""Remove Fast DDS shared-memory files no live process maps or holds open.

A process killed with SIGKILL (a crash, a test that kills a node, a timeout) leaves
its /dev/shm/fastrtps_* segment and port files behind; a later participant on the
same domain can pick the stale port and then never receive what others publish.
Run by scripts/env.sh and by hcs_sim_tools.graph.Graph before any ROS process starts
(cheap: one pass over /proc). ROS-free.
"""
import os
import sys

SHM = '/dev/shm'


def in_use() -> set:
    used = set()
    for pid in filter(str.isdigit, os.listdir('/proc')):
        try:
            with open(f'/proc/{pid}/maps') as f:
                for line in f:
                    if '/dev/shm/' in line:
                        used.add(line.rsplit('/', 1)[-1].strip().replace(' (deleted)', ''))
            for fd in os.listdir(f'/proc/{pid}/fd'):
                try:
                    target = os.readlink(f'/proc/{pid}/fd/{fd}')
                except OSError:
                    continue
                if target.startswith(SHM + '/'):
                    used.add(target[len(SHM) + 1:])
        except OSError:
            continue
    return used


def clean() -> int:
    """Remove stale files; returns how many were removed."""
    try:
        names = [n for n in os.listdir(SHM) if n.startswith(('fastrtps_', 'sem.fastrtps_'))]
    except OSError:
        return 0
    if not names:
        return 0
    used = in_use()
    removed = 0
    for n in names:
        base = n[4:] if n.startswith('sem.') else n
        stem = base[:-3] if base.endswith('_el') else base
        if base in used or stem in used or n in used:
            continue
        try:
            os.unlink(os.path.join(SHM, n))
            removed += 1
        except OSError:
            pass
    return removed


def main() -> int:
    removed = clean()
    if removed and '-v' in sys.argv:
        print(f'dds_shm: removed {removed} stale Fast DDS shared-memory files', file=sys.stderr)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
