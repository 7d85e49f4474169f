"""Compile the plant kernels into numba's cache: `python -m hcs_plant_sim.warm_cache`.

Run by scripts/setup.sh, so that a node's first plant loads the kernels from the cache
(`__pycache__` beside kernels.py) instead of compiling them. Prints, per kernel, whether
it came from the cache or was compiled, and exits 1 when a kernel failed to compile."""
from __future__ import annotations

import sys
import time


def main() -> int:
    t0 = time.perf_counter()
    try:
        from hcs_plant_sim import kernels
        status = kernels.ensure_compiled()
    except Exception as exc:  # noqa: BLE001 - report and fail the setup step
        print(f'warm_cache: {exc}', file=sys.stderr)
        return 1
    wall = time.perf_counter() - t0
    compiled = sorted(k for k, v in status.items() if v == 'compiled')
    print(f'warm_cache: {len(status)} plant kernels ready in {wall:.1f} s '
          f'({len(compiled)} compiled{": " + ", ".join(compiled) if compiled else ", all from the cache"})')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
