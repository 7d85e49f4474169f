"""100 000 random frames (random IDs, DLCs, payloads, extended/RTR/error flags, plus
valid, replayed and corrupted DBC frames) on a python-can `virtual` bus through the
drivers' receive cores: no exception, every frame counted
(rx == accepted + ignored + sum of rejects), every output sample finite."""
import math
import random
import uuid

import can
import pytest

from hcs_can.codec import CanCodec
from hcs_drivers import mru_frames as mru
from hcs_drivers import servo_frames as servo
from hcs_drivers import winch_frames as winch
from hcs_drivers.frame_receiver import RX_REJECT_REASONS, FrameReceiver

N_FRAMES = 100_000


def _random_frame(rng: random.Random, codec: CanCodec, ids: list[int], alive: dict) -> can.Message:
    kind = rng.random()
    if kind < 0.25:  # a valid frame of the DBC, correct counter, random values and status
        name = rng.choice(codec.frame_names)
        vals = {}
        for sig in codec.signal_names(name):
            lo, hi, _ = codec.signal_range(name, sig)
            vals[sig] = rng.uniform(lo, hi)
        c = alive[name] = (alive.get(name, -1) + 1) & 0xF
        if rng.random() < 0.1:
            c = alive[name] = (c - 1) & 0xF  # replayed counter (frozen sender)
        data = bytearray(codec.encode(name, vals, counter=c, status=rng.choice([0, 0, 0, 1, 4])))
        if rng.random() < 0.2:
            data[rng.randrange(8)] ^= 1 << rng.randrange(8)  # corrupted in flight
        return can.Message(arbitration_id=codec.frame_id(name), is_extended_id=False, data=data)
    ext = rng.random() < 0.2
    rtr = rng.random() < 0.1
    err = rng.random() < 0.05
    if ext:
        fid = rng.randrange(1 << 29)
    elif rng.random() < 0.5:
        fid = rng.choice(ids)
    else:
        fid = rng.randrange(1 << 11)
    dlc = rng.randrange(9)
    data = bytes(rng.randrange(256) for _ in range(dlc))
    return can.Message(arbitration_id=fid, is_extended_id=ext, is_remote_frame=rtr,
                       is_error_frame=err, dlc=dlc, data=b'' if rtr else data, check=False)


@pytest.mark.parametrize('driver', ['mru', 'winch', 'servo'])
def test_random_frames_all_counted(driver):
    codec = CanCodec()
    frames = {'mru': mru.FRAMES, 'winch': winch.FRAMES, 'servo': ('SERVO_STATUS', 'ESTOP')}[driver]
    assembler = {'mru': mru.MruAssembler(10), 'winch': winch.WinchAssembler(10),
                 'servo': None}[driver]
    receiver = FrameReceiver(codec, frames)
    channel = f'fuzz-{uuid.uuid4().hex}'
    tx = can.Bus(interface='virtual', channel=channel)
    rx = can.Bus(interface='virtual', channel=channel)
    rng = random.Random(20261212 + len(driver))
    ids = [codec.frame_id(n) for n in codec.frame_names]
    alive = {}
    sent = received = 0
    samples = 0
    t = 0.0
    try:
        while sent < N_FRAMES:
            for _ in range(min(1000, N_FRAMES - sent)):
                tx.send(_random_frame(rng, codec, ids, alive))
                sent += 1
            while True:
                msg = rx.recv(timeout=0)
                if msg is None:
                    break
                received += 1
                t += 0.001
                dec = receiver.process(msg)
                if dec is not None and assembler is not None:
                    out = assembler.feed(dec, t)
                    if out is not None:
                        samples += 1
                        for k, v in vars(out).items():
                            if isinstance(v, float):
                                assert math.isfinite(v), (k, v)
    finally:
        tx.shutdown()
        rx.shutdown()
    assert received == sent == N_FRAMES
    st = receiver.stats()
    assert st['rx'] == N_FRAMES
    assert st['rx'] == st['accepted'] + st['ignored'] + sum(st[f'rejected_{r}'] for r in RX_REJECT_REASONS)
    # every reject path was exercised, and valid frames got through
    for reason in ('unknown_id', 'extended_id', 'remote_frame', 'error_frame', 'dlc', 'checksum',
                   'counter'):
        assert st[f'rejected_{reason}'] > 0, reason
    assert st['accepted'] > 1000 and st['ignored'] > 1000
    if assembler is not None:
        assert samples > 100


def test_servo_core_never_unsafe_on_random_commands():
    rng = random.Random(7)
    core = servo.ServoCommandCore(timeout_s=0.05, resend_period_s=0.01, t0_s=0.0,
                                  estop_timeout_s=0.5)
    tokens = [0, 1, 0xFEED, 2**64 - 1]
    seq = {t: 0 for t in tokens}
    codec = CanCodec()
    specials = [math.nan, math.inf, -math.inf, 1e308, -1e308, 1.0000001, -1.5, 0.0, 'x', None]
    modes = list(servo.MODES) + ['', 'compensating', 'RESET', 'x' * 100]
    t = 0.0
    for i in range(20_000):
        t += rng.choice([0.001, 0.005, 0.02, 0.2])
        if rng.random() < 0.3:
            u = rng.choice(specials)
        else:
            u = rng.uniform(-3, 3)
        r = rng.random()
        if r < 0.6:
            tok = rng.choice(tokens)
            seq[tok] += rng.choice([1, 1, 1, 1, 0, 2])
            out = core.command(u, rng.choice(modes), t, tok, seq[tok], rng.randrange(3))
        elif r < 0.65:
            out = core.set_estop(rng.random() < 0.3, t)
        elif r < 0.7:
            out = core.estop_heartbeat(t)
        else:
            out = core.check(t)
        if out is None:
            continue
        sig, status = out
        spool = sig['Servo_SpoolCommand']
        assert math.isfinite(spool) and -1.0 <= spool <= 1.0
        if sig['Servo_BrakeRelease']:
            assert sig['Servo_Mode'] == servo.MODE_ENUM['COMPENSATING']
        else:
            assert spool == 0.0
        data = codec.encode('SERVO_CMD', sig, counter=i, status=status)  # never raises
        assert codec.last_encode_clamped == []
        codec.decode(codec.frame_id('SERVO_CMD'), data)
    assert core.non_finite > 0 and core.clamped > 0 and core.unknown_mode > 0
