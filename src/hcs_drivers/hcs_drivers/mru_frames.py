"""MRU frames -> one motion sample (ROS-free).

MRU_HEAVE drives the output: every accepted heave frame yields a sample with the
latest MRU_ATTITUDE and MRU_RATES (none until both have been received once: at
start-up that is "no sample yet", which the controller's input timeout covers).
The sample is valid only when neither part is stale and every part reports status
0 (DBC: bit0 sensor fault, bit1 not aligned/settling, bit2 degraded). Stale is
counted in heave frames, not seconds: a part missing for more than `stale_after`
heave frames is stale. (A time limit would flag a stall of the whole device or of
this process, when the heave frame of a burst arrives before its parts, as an
invalid sample; a stall is an input timeout, which the controller's watchdog judges.)
"""
from __future__ import annotations

from dataclasses import dataclass

from hcs_can.codec import Decoded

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
    def __init__(self, stale_after: int):
        if int(stale_after) < 1:
            raise ValueError('stale_after must be >= 1 frame')
        self.stale_after = int(stale_after)
        self._triggers = 0
        self._att: tuple[int, Decoded] | None = None
        self._rates: tuple[int, Decoded] | None = None
        self.samples = 0
        self.incomplete_dropped = 0
        self.invalid_samples = 0
        self.stale_samples = 0
        self.status_samples = 0

    def reset(self):
        self._att = self._rates = None

    def feed(self, dec: Decoded, t_s: float) -> MruSample | None:
        """Feed one accepted frame (t_s: receive time, monotonic seconds; informative)."""
        if dec.name == 'MRU_ATTITUDE':
            self._att = (self._triggers, dec)
            return None
        if dec.name == 'MRU_RATES':
            self._rates = (self._triggers, dec)
            return None
        if dec.name != 'MRU_HEAVE':
            return None
        if self._att is None or self._rates is None:
            # start-up: a part never received yet is "no sample" (the consumer's input
            # timeout covers it), not an invalid one
            self.incomplete_dropped += 1
            return None
        self._triggers += 1
        s = dec.signals
        stale = []
        status = dec.status
        roll = pitch = roll_rate = pitch_rate = 0.0
        for part, held in (('MRU_ATTITUDE', self._att), ('MRU_RATES', self._rates)):
            if held is None:
                stale.append(part)
                continue
            k_part, d = held
            if self._triggers - k_part > self.stale_after:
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
