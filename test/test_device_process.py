"""The emulated devices in their own process (drivers/device_process.py): what the
fault tests call on them reaches the bus, a malformed frame goes out as it was made,
a bad request is an error in the caller, and the process ends cleanly."""
from __future__ import annotations

import gc
import time

import can
import pytest

from hcs_common import realtime
from hcs_can.bus import open_bus
from hcs_can.codec import CanCodec
from hcs_sim_tools.graph import Graph
from hcs_sim_tools.device_process import DeviceProcess, DeviceProcessError

pytestmark = pytest.mark.graph
CODEC = CanCodec()


def drain(bus, wanted, timeout_s=5.0):
    out = []
    deadline = time.monotonic() + timeout_s
    while len(out) < wanted and time.monotonic() < deadline:
        m = bus.recv(0.05)
        if m is not None:
            out.append(m)
    return out


def test_device_process_sends_what_it_is_told(tmp_path):
    with Graph(tmp_path) as g:
        srv = g.start_can()
        listen = open_bus('remote', srv.url)
        devs = DeviceProcess(srv.url, can_filters=CODEC.acceptance_filters(()))
        try:
            devs.set('WINCH_RELVEL', RelVel_Velocity=0.25)
            t = devs.send('WINCH_RELVEL')
            assert t is not None and abs(time.monotonic() - t) < 5.0   # one clock for both
            m = drain(listen, 1)[0]
            assert CODEC.decode_message(m).signals['RelVel_Velocity'] == pytest.approx(0.25, abs=1e-3)
            # a remote frame with a DLC and no data: sent as made, not "repaired"
            raw = can.Message(arbitration_id=0x123, is_extended_id=False, is_remote_frame=True, dlc=8)
            assert devs.send_raw(raw)
            m = drain(listen, 1)[0]
            assert (m.arbitration_id, m.is_remote_frame, m.dlc) == (0x123, True, 8)

            devs.start({'WINCH_RELVEL': 100, 'MRU_HEAVE': 100})
            devs.silent.add('MRU_HEAVE')
            assert 'MRU_HEAVE' in devs.silent and 'WINCH_RELVEL' not in devs.silent
            devs.stats(reset_gaps=True)
            time.sleep(0.1)
            while listen.recv(0.0) is not None:   # frames sent before the silence
                pass
            ids = {x.arbitration_id for x in drain(listen, 40)}
            assert ids == {CODEC.frame_id('WINCH_RELVEL')}
            devs.silent.discard('MRU_HEAVE')
            time.sleep(0.3)
            st = devs.stats()
            assert st['sent']['MRU_HEAVE'] > 0 and st['send_errors'] == 0
            assert set(st['max_late_s']) <= {'WINCH_RELVEL', 'MRU_HEAVE'}

            with pytest.raises(DeviceProcessError, match='NO_SUCH_FRAME'):
                devs.send('NO_SUCH_FRAME')
            assert devs.send('WINCH_RELVEL') is not None   # the child went on
        finally:
            code = devs.close()
            listen.shutdown()
        assert code == 0
        with pytest.raises(DeviceProcessError, match='exited'):
            devs.send('WINCH_RELVEL')


def test_pause_collector_switches_the_collector_off_and_back():
    assert gc.isenabled()
    resume = realtime.pause_collector()
    try:
        assert not gc.isenabled() and gc.get_freeze_count() > 0
    finally:
        resume()
    assert gc.isenabled() and gc.get_freeze_count() == 0
