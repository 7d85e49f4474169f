"""The servo valve's direction-dependent flow gain and its inverse (ROS-free).

The winch does not move the rope equally fast both ways for the same spool opening
(hcs_plant_sim/hydraulics.py, the orifice law of a critically-centred valve): hoisting,
the supply drives oil across the orifice into the loaded chamber, dp = p_s - p_L;
paying out, the loaded chamber's oil leaves through the balance valve, dp = p_s + p_L
- p_bv. With the 30 t load (p_L = 118 bar), 300 bar supply and the 20 bar balance valve
(config/plant.yaml, its sizing block) full spool moves the rope at 2.01 m/s hoisting and
2.97 m/s paying out: the loop gain jumps by x1.48 wherever the spool crosses 0, i.e.
at every wave reversal of the winch. With a single K the loop then hoists too slowly
and pays out too fast, the feedforward u_ff = -v/K is 25 % off either way, and the
wave residual of a lowering run (spool mostly paying out) differs from that of a
station-keeping run (spool reversing at every wave).

Every electro-hydraulic drive with an asymmetric valve or actuator is linearised the
same way: the control law computes a command c in units of rope speed / K (c K = the
hoisting rope speed it asks for, K = `rope_speed_gain_mps`), and the inverse of the
valve's static flow gain turns it into the spool opening:

    x = c K / v_hoist    (c >= 0)        v_hoist  = rope speed at full spool hoisting
    x = c K / v_payout   (c <  0)        v_payout = rope speed at full spool paying out

(`spool_hoist_speed_mps`, `spool_payout_speed_mps`; commissioned by driving full spool
each way, or from the valve data and the static load pressure; 0 = K, i.e. no
correction that way). The map is continuous, monotone and 0 at 0, so limits map to
limits and the command's sign is the spool's.
"""
from __future__ import annotations

import numpy as np


class ValveGain:
    """x = to_spool(c), c = from_spool(x) for arrays or scalars (see the module doc)."""

    def __init__(self, rope_speed_gain_mps: float, hoist_speed_mps: float = 0.0,
                 payout_speed_mps: float = 0.0):
        k = float(rope_speed_gain_mps)
        if not k > 0:
            raise ValueError(f'rope_speed_gain_mps must be > 0, got {rope_speed_gain_mps}')
        v_h = float(hoist_speed_mps) or k
        v_p = float(payout_speed_mps) or k
        if not (v_h > 0 and v_p > 0 and np.isfinite(v_h) and np.isfinite(v_p)):
            raise ValueError(f'spool speeds must be finite and >= 0, got {hoist_speed_mps}, {payout_speed_mps}')
        self.k_mps, self.hoist_speed_mps, self.payout_speed_mps = k, v_h, v_p
        self.identity = v_h == k and v_p == k
        # 0-d arrays: numpy combines them with arrays faster than with Python floats
        self._to = (np.asarray(k / v_h), np.asarray(k / v_p))
        self._from = (np.asarray(v_h / k), np.asarray(v_p / k))
        self._zero = np.asarray(0.0)

    def to_spool(self, c):
        """Spool command for the normalised rope-speed command c."""
        if self.identity:
            return c
        up, down = self._to
        return c * np.where(c >= self._zero, up, down)

    def from_spool(self, x):
        """The normalised rope-speed command that opens the spool to x."""
        if self.identity:
            return x
        up, down = self._from
        return x * np.where(x >= self._zero, up, down)
