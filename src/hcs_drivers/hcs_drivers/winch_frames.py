"""Winch sensor and E-stop frames -> samples (ROS-free).

WINCH_RELVEL (the measurement the control loop runs on) drives the output: every
accepted frame yields a sample with the latest WINCH_ENCODER and WINCH_PRESSURE
(none until both have been received once: "no sample yet" at start-up). valid
only when neither part is stale (missing for more than `stale_after` relvel
frames; counted in frames for the reason given in mru.py) and all status nibbles
are 0. `status` is the OR of the three status nibbles (0 = OK), as for the MRU.
ESTOP frames -> (active, source). `EStopHeartbeat`: the panel sends ESTOP at a fixed
rate (>= 10 Hz); once heard, no frame for `timeout_s` is a silent panel, which the
driver reports as an active E-stop (source `panel_silent`).
DECK_RANGE (the boom-tip range sensor, optional): its latest range and rate ride
along in every sample with their own `deck_range_valid` (received, not stale, status
0); a missing or faulty range sensor never invalidates the winch sample (the
controller then feeds forward from the MRU only).
"""
from __future__ import annotations

from dataclasses import dataclass

from hcs_can.codec import Decoded

FRAMES = ('WINCH_RELVEL', 'WINCH_ENCODER', 'WINCH_PRESSURE', 'DECK_RANGE', 'ESTOP')


@dataclass
class WinchSample:
    relative_velocity_mps: float
    drum_speed_radps: float
    rope_length_m: float
    rope_speed_mps: float
    load_pressure_pa: float
    supply_pressure_pa: float
    valid: bool
    status: int
    stale: tuple
    deck_range_m: float = 0.0
    deck_range_rate_mps: float = 0.0
    deck_range_valid: bool = False


@dataclass
class EStopSample:
    active: bool
    source: str
    status: int


def estop_fail_safe(dec: Decoded) -> bool:
    """An ESTOP frame that asks to stop is honoured even with a repeated alive
    counter (a frozen panel that says "stop" must still stop the crane)."""
    return dec.name == 'ESTOP' and (dec.signals['EStop_Active'] >= 0.5 or dec.status != 0)


class WinchAssembler:
    def __init__(self, stale_after: int):
        if int(stale_after) < 1:
            raise ValueError('stale_after must be >= 1 frame')
        self.stale_after = int(stale_after)
        self._triggers = 0
        self._enc: tuple[int, Decoded] | None = None
        self._press: tuple[int, Decoded] | None = None
        self._range: tuple[int, Decoded] | None = None
        # each starts at 0
        self.samples = self.range_valid_samples = self.incomplete_dropped = self.invalid_samples = 0
        self.stale_samples = self.status_samples = self.estops = 0

    def reset(self):
        self._enc = self._press = self._range = None

    def feed(self, dec: Decoded, t_s: float):
        """WinchSample on WINCH_RELVEL, EStopSample on ESTOP, else None."""
        name = dec.name
        if name == 'WINCH_ENCODER':
            self._enc = (self._triggers, dec)
            return None
        if name == 'WINCH_PRESSURE':
            self._press = (self._triggers, dec)
            return None
        if name == 'DECK_RANGE':
            self._range = (self._triggers, dec)
            return None
        if name == 'ESTOP':
            self.estops += 1
            s = dec.signals
            # A non-zero status on the E-stop chain is itself a reason to stop.
            active = bool(round(s['EStop_Active'])) or dec.status != 0
            return EStopSample(active, f"source_{int(round(s['EStop_Source']))}", dec.status)
        if name != 'WINCH_RELVEL':
            return None
        if self._enc is None or self._press is None:
            # start-up: a part never received yet is "no sample" (the consumer's input
            # timeout covers it), not an invalid one
            self.incomplete_dropped += 1
            return None
        self._triggers += 1
        stale = []
        status = dec.status
        drum = length = rope_speed = load = supply = 0.0
        for part, held in (('WINCH_ENCODER', self._enc), ('WINCH_PRESSURE', self._press)):
            if held is None:
                stale.append(part)
                continue
            if self._triggers - held[0] > self.stale_after:
                stale.append(part)
            status |= held[1].status
        if self._enc is not None:
            e = self._enc[1].signals
            drum, length, rope_speed = e['Enc_DrumSpeed'], e['Enc_RopeLength'], e['Enc_RopeSpeed']
        if self._press is not None:
            p = self._press[1].signals
            load, supply = p['Press_Load'], p['Press_Supply']
        valid = not stale and status == 0
        rng = self._range
        range_m = range_rate = 0.0
        range_ok = False
        if rng is not None:
            range_m = rng[1].signals['DeckRange_Range']
            range_rate = rng[1].signals['DeckRange_Rate']
            range_ok = self._triggers - rng[0] <= self.stale_after and rng[1].status == 0
        self.range_valid_samples += range_ok
        self.samples += 1
        self.invalid_samples += not valid
        self.stale_samples += bool(stale)
        self.status_samples += bool(status)
        return WinchSample(dec.signals['RelVel_Velocity'], drum, length, rope_speed, load, supply,
                           valid, status & 0xFF, tuple(stale), range_m, range_rate, range_ok)

    def stats(self) -> dict:
        return {'samples': self.samples, 'incomplete_dropped': self.incomplete_dropped,
                'invalid_samples': self.invalid_samples,
                'stale_samples': self.stale_samples, 'status_samples': self.status_samples,
                'deck_range_valid_samples': self.range_valid_samples,
                'estop_frames': self.estops}


class EStopHeartbeat:
    """The E-stop panel's heartbeat: silent once no ESTOP frame arrived for timeout_s
    after the first one (before it nothing was lost: the servo driver holds STOP)."""

    def __init__(self, timeout_s: float):
        if not timeout_s > 0:
            raise ValueError('estop_timeout_s must be > 0')
        self.timeout_s = float(timeout_s)
        self.last_s: float | None = None
        self.silences = 0
        self._silent = False
        self._next_report_s = 0.0

    def frame(self, t_s: float) -> None:
        self.last_s = float(t_s)
        self._silent = False

    def silent(self, t_s: float) -> bool:
        return self.last_s is not None and t_s - self.last_s > self.timeout_s

    def due(self, t_s: float) -> bool:
        """True when a panel_silent E-stop is to be published now: at the onset of a
        silence (counted) and every timeout_s while it lasts."""
        if not self.silent(t_s):
            return False
        if not self._silent:
            self._silent = True
            self.silences += 1
            self._next_report_s = t_s
        if t_s >= self._next_report_s:
            self._next_report_s = t_s + self.timeout_s
            return True
        return False
