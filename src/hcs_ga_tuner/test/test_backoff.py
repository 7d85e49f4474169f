import pytest

from hcs_common.config import ConfigError
from hcs_ga_tuner.backoff import Backoff


def test_doubles_up_to_the_cap_and_resets():
    b = Backoff(0.5, 4.0)
    assert b.ready(0.0)
    delays = [b.failure(10.0) for _ in range(6)]
    assert delays == [0.5, 1.0, 2.0, 4.0, 4.0, 4.0]
    assert not b.ready(13.9) and b.ready(14.0)
    b.success()
    assert b.ready(0.0) and b.delay_s == 0.0


def test_bad_backoff_configuration():
    with pytest.raises(ConfigError):
        Backoff(0.0, 1.0)
    with pytest.raises(ConfigError):
        Backoff(2.0, 1.0)
