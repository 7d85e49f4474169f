"""Sea-state estimate over a sliding window of samples (ROS-free).

The tuner feeds it the MRU heave (m) -- or any wave-driven signal such as the
relative velocity -- with sample times, and asks for the dominant angular
frequency and the harmonic-equivalent amplitude over the last ``window_s``:

- the samples are linearly resampled onto a uniform grid (``resample_hz``), so
  jittered or dropped samples do not bias the spectrum, then the mean and linear
  trend are removed;
- dominant frequency: the peak of the Hann-windowed, zero-padded FFT magnitude
  inside [min_freq_radps, max_freq_radps], refined by parabolic interpolation of the
  log magnitude around the peak bin;
- amplitude: sqrt(2) * RMS of the detrended window, i.e. the amplitude of the
  harmonic wave with the same energy (exact for a sine; for an irregular sea it is
  Hs / (2 sqrt 2) with Hs = 4 sigma).

``estimate()`` returns None until the window holds ``min_window_s`` of data.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from hcs_common.config import ConfigError

from hcs_ga_tuner.ga_base import check_float


@dataclass(frozen=True)
class SeaState:
    dominant_freq_radps: float
    amplitude: float          # unit of the signal (m for heave)
    rms: float
    span_s: float             # time covered by the samples used
    n_samples: int


class SeaStateEstimator:
    def __init__(self, window_s: float = 60.0, min_window_s: float = 20.0,
                 min_freq_radps: float = 0.2, max_freq_radps: float = 6.0,
                 resample_hz: float = 10.0, zero_pad: int = 8):
        src = 'SeaStateEstimator'
        self.window_s = check_float(window_s, 'window_s', src, 0.0, lo_exclusive=True)
        self.min_window_s = check_float(min_window_s, 'min_window_s', src, 0.0, lo_exclusive=True)
        if self.min_window_s > self.window_s:
            raise ConfigError(src, 'min_window_s', f'must be <= window_s ({self.window_s}), got {min_window_s}')
        self.fmin = check_float(min_freq_radps, 'min_freq_radps', src, 0.0, lo_exclusive=True)
        self.fmax = check_float(max_freq_radps, 'max_freq_radps', src, 0.0, lo_exclusive=True)
        if not self.fmin < self.fmax:
            raise ConfigError(src, 'max_freq_radps', f'must be > min_freq_radps ({self.fmin}), got {self.fmax}')
        self.fs = check_float(resample_hz, 'resample_hz', src, 0.0, lo_exclusive=True)
        if 2 * math.pi * self.fs / 2 <= self.fmax:
            raise ConfigError(src, 'resample_hz', f'Nyquist ({math.pi * self.fs:.3f} rad/s) must exceed '
                              f'max_freq_radps ({self.fmax})')
        self.zero_pad = max(1, int(zero_pad))
        self._t: deque = deque()
        self._x: deque = deque()
        self.rejected = 0

    def clear(self) -> None:
        self._t.clear()
        self._x.clear()

    def add(self, t_s: float, value: float) -> bool:
        """Add one sample; non-finite values and times going backwards are rejected (counted)."""
        if not (math.isfinite(t_s) and math.isfinite(value)) or (self._t and t_s <= self._t[-1]):
            if self._t and math.isfinite(t_s) and t_s < self._t[-1] - self.window_s:
                self.clear()  # the clock jumped back (sim restart): start over
            self.rejected += 1
            return False
        self._t.append(float(t_s))
        self._x.append(float(value))
        while self._t and self._t[0] < t_s - self.window_s:
            self._t.popleft()
            self._x.popleft()
        return True

    def add_many(self, t_s, values) -> None:
        for t, v in zip(np.asarray(t_s, float), np.asarray(values, float)):
            self.add(float(t), float(v))

    @property
    def span_s(self) -> float:
        return self._t[-1] - self._t[0] if len(self._t) > 1 else 0.0

    def estimate(self) -> SeaState | None:
        if self.span_s < self.min_window_s:
            return None
        t = np.fromiter(self._t, float)
        x = np.fromiter(self._x, float)
        n = int(self.span_s * self.fs) + 1
        tu = t[0] + np.arange(n) / self.fs
        xu = np.interp(tu, t, x)
        xu = xu - np.polyval(np.polyfit(tu - tu[0], xu, 1), tu - tu[0])
        rms = float(np.sqrt(np.mean(xu * xu)))
        nfft = 1 << int(math.ceil(math.log2(n * self.zero_pad)))
        spec = np.abs(np.fft.rfft(xu * np.hanning(n), nfft))
        w = 2 * math.pi * np.fft.rfftfreq(nfft, 1.0 / self.fs)
        band = np.nonzero((w >= self.fmin) & (w <= self.fmax))[0]
        if band.size == 0 or rms == 0.0:
            return SeaState(math.nan, 0.0, rms, self.span_s, len(t))
        k = int(band[np.argmax(spec[band])])
        freq = w[k]
        if 0 < k < spec.size - 1 and spec[k - 1] > 0 and spec[k + 1] > 0:
            a, b, c = np.log(spec[k - 1:k + 2])
            den = a - 2 * b + c
            if den < 0:
                freq = w[k] + 0.5 * (a - c) / den * (w[1] - w[0])
        return SeaState(float(freq), math.sqrt(2.0) * rms, rms, self.span_s, len(t))
