import math

import pytest

from hcs_common.latency_window import LatencyWindow


def test_percentiles_over_the_last_samples_in_ms():
    w = LatencyWindow(size=100)
    for k in range(1, 201):           # 1..200 ms; the window keeps 101..200
        w.add(k * 1e-3)
    st = w.stats('x_')
    assert st['x_n'] == 100 and st['x_total'] == 200
    assert st['x_p50_ms'] == pytest.approx(150.5)
    assert st['x_p99_ms'] == pytest.approx(199.01)
    assert st['x_max_ms'] == pytest.approx(200.0)


def test_bad_samples_are_counted_not_kept():
    w = LatencyWindow(size=10)
    assert not w.add(math.nan) and not w.add(-1e-3) and not w.add(math.inf)
    st = w.stats()
    assert st['rejected'] == 3 and st['n'] == 0 and math.isnan(st['p99_ms'])
    with pytest.raises(ValueError):
        LatencyWindow(size=0)
