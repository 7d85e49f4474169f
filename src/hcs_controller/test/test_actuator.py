"""ActuatorMonitor: what makes the controller leave COMPENSATING (FAULT_ACTUATOR)."""
from hcs_controller.actuator import ActuatorMonitor

OK = {'latched': False, 'latch_reason': '', 'mode_sent': 'COMPENSATING', 'spool_sent': 0.2,
      'brake_released_sent': True, 'authority_bound': True, 'commands_refused': 0,
      'amp_seen': True, 'amp_fault_latched': False, 'amp_watchdog_tripped': False,
      'amp_brake_engaged': False, 'amp_spool_position': 0.2}


def test_nothing_is_checked_before_the_first_status():
    m = ActuatorMonitor(0.2, 0.25)
    assert m.check(100.0, True) == '' and m.blocking() == ''


def test_a_following_actuator_is_ok_and_a_lost_status_is_not():
    m = ActuatorMonitor(0.2, 0.25)
    m.on_status(OK, 0.0)
    assert m.check(0.1, True) == '' and m.check(0.19, False) == ''
    assert m.check(0.21, False).startswith('servo status lost')


def test_latches_block_and_fault_at_once():
    m = ActuatorMonitor(0.2, 0.25)
    m.on_status({**OK, 'latched': True, 'latch_reason': 'watchdog'}, 0.0)
    assert m.check(0.0, True) == 'servo driver latched (watchdog)' == m.blocking()
    m.on_status({**OK, 'amp_fault_latched': True}, 0.01)
    assert m.check(0.01, False) == 'amplifier fault latched' == m.blocking()
    m.on_status({**OK, 'amp_fault_latched': True, 'amp_seen': False}, 0.02)
    assert m.blocking() == ''      # a stale amplifier state is not trusted either way


def test_a_held_brake_is_a_fault_after_the_grace_time():
    m = ActuatorMonitor(1.0, 0.25)
    m.on_status({**OK, 'brake_released_sent': False, 'mode_sent': 'STOP'}, 0.0)
    assert m.check(0.0, True) == '' and m.check(0.25, True) == ''
    assert m.check(0.26, True) == 'servo driver holds the brake (sends STOP)'
    assert m.check(0.27, False) == ''           # not releasing: nothing to hold against
    m.on_status({**OK, 'amp_brake_engaged': True}, 0.3)
    assert m.check(0.3, True) == '' and m.check(0.56, True) == 'amplifier brake engaged'


def test_an_amplifier_that_stops_reporting_is_lost():
    m = ActuatorMonitor(0.2, 0.25)
    m.on_status({**OK, 'amp_seen': False}, 0.0)
    assert m.check(0.0, True) == ''              # no amplifier on this bus (yet)
    m.on_status(OK, 0.01)
    m.on_status({**OK, 'amp_seen': False}, 0.02)
    assert m.check(0.02, False) == 'amplifier status lost'
