"""MRU frames -> one motion sample (ROS-free).

MRU_HEAVE drives the output: every accepted heave frame yields a sample with the
latest MRU_ATTITUDE and MRU_RATES (none until both have been received once: at
start-up that is "no sample yet", which the controller's input timeout covers). The sample is valid only when both of them are
fresh (received within `stale_timeout_s` of the heave frame) and every part reports
status 0 (DBC: bit0 sensor fault, bit1 not aligned/settling, bit2 degraded).
"""
from __future__ import annotations

from dataclasses import dataclass

from hcs_common.can_codec import Decoded

FRAMES = ('MRU_HEAVE', 'MRU_ATTITUDE', 'MRU_RATES')


@dataclass
class MruSample:
    heave_m: float
    heave_rate_mps: float
    heave_accel_mps2: float
    roll_rad: float
    pitch_rad: float
    roll_rate_radps: float
    pitch_rate_radps: float
    valid: bool
    status: int       # OR of the status nibbles of the three frames (0 = OK)
    stale: tuple      # names of the parts that were stale or missing


class MruAssembler:
    def __init__(self, stale_timeout_s: float):
        self.stale_timeout_s = float(stale_timeout_s)
        self._att: tuple[float, Decoded] | None = None
        self._rates: tuple[float, Decoded] | None = None
        self.samples = 0
        self.incomplete_dropped = 0
        self.invalid_samples = 0
        self.stale_samples = 0
        self.status_samples = 0

    def reset(self):
        self._att = self._rates = None

    def feed(self, dec: Decoded, t_s: float) -> MruSample | None:
        """Feed one accepted frame received at t_s (monotonic seconds)."""
        if dec.name == 'MRU_ATTITUDE':
            self._att = (t_s, dec)
            return None
        if dec.name == 'MRU_RATES':
            self._rates = (t_s, dec)
            return None
        if dec.name != 'MRU_HEAVE':
            return None
        if self._att is None or self._rates is None:
            # start-up: a part never received yet is "no sample" (the consumer's input
            # timeout covers it), not an invalid one
            self.incomplete_dropped += 1
            return None
        s = dec.signals
        stale = []
        status = dec.status
        roll = pitch = roll_rate = pitch_rate = 0.0
        for part, held in (('MRU_ATTITUDE', self._att), ('MRU_RATES', self._rates)):
            if held is None:
                stale.append(part)
                continue
            t_part, d = held
            if t_s - t_part > self.stale_timeout_s:
                stale.append(part)
            status |= d.status
        if self._att is not None:
            roll, pitch = self._att[1].signals['MRU_Roll'], self._att[1].signals['MRU_Pitch']
        if self._rates is not None:
            roll_rate = self._rates[1].signals['MRU_RollRate']
            pitch_rate = self._rates[1].signals['MRU_PitchRate']
        valid = not stale and status == 0
        self.samples += 1
        if not valid:
            self.invalid_samples += 1
        if stale:
            self.stale_samples += 1
        if status:
            self.status_samples += 1
        return MruSample(s['MRU_Heave'], s['MRU_HeaveRate'], s['MRU_HeaveAccel'],
                         roll, pitch, roll_rate, pitch_rate, valid, status & 0xFF, tuple(stale))

    def stats(self) -> dict:
        return {'samples': self.samples, 'incomplete_dropped': self.incomplete_dropped,
                'invalid_samples': self.invalid_samples,
                'stale_samples': self.stale_samples, 'status_samples': self.status_samples}
