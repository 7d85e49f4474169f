"""``recover BROKEN.mcap -o FIXED.mcap``: restore a recording cut by a crash."""
from __future__ import annotations

import argparse
import sys

from hcs_bag.bag_reader import BagError


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog='recover', description='Restore an MCAP cut by a crash (SIGKILL, power loss): '
        'keeps every complete chunk, skips corrupt ones, writes a finished file.')
    ap.add_argument('input', help='truncated or damaged .mcap')
    ap.add_argument('-o', '--output', required=True, help='where to write the repaired .mcap')
    args = ap.parse_args(argv)
    from hcs_bag.recover import recover
    try:
        res = recover(args.input, args.output)
    except BagError as exc:
        print(f'recover: {exc}', file=sys.stderr)
        return 1
    except OSError as exc:
        print(f'recover: {exc.filename or args.output}: {exc.strerror}', file=sys.stderr)
        return 1
    print(res.describe())
    return 0


if __name__ == '__main__':
    sys.exit(main())
