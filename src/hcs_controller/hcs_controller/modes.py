"""The controller's safety state machine (ROS-free).

Modes and fault bits are those of hcs_common.modes: IDLE, ARMED, COMPENSATING, HOLD,
FAULT, STOP. HOLD, FAULT and STOP mean spool 0 and brake engaged.

Automatic transitions, evaluated every control period from the active conditions
(the FAULT_* bits of hcs_common.modes):
  E-stop active                        any mode        -> STOP   (latched)
  a fault condition (FAULT_FLAGS)      ARMED, COMPENSATING, HOLD -> FAULT (latched)
  an input timeout (TIMEOUT_FLAGS)     ARMED, COMPENSATING -> HOLD (stays until re-armed)
  In IDLE nothing is controlled: a timeout or a fault condition is reported (status
  fault_flags, /diagnostics) and blocks arming, but is not latched. Before the first
  sensor samples arrive every input counts as timed out, and a driver's first sample
  may be invalid while its other frames are still missing; the controller waits in
  IDLE instead of latching a FAULT that would need a RESET.
Requested transitions (SetMode service):
  ARMED         from IDLE; from COMPENSATING (stop compensating); from HOLD (re-arm);
                only while no condition is active
  COMPENSATING  from ARMED only, while no condition is active
  IDLE          from ARMED, COMPENSATING
  HOLD          from IDLE, ARMED, COMPENSATING (operator hold)
  STOP          from any mode (operator stop, latched like an E-stop)
  RESET         HOLD, FAULT, STOP -> IDLE, only when the cause is gone (no condition
                active, E-stop released); clears the latched causes
  Requesting the current mode succeeds and changes nothing. Everything else is
  refused with a message saying why.
"""
from __future__ import annotations

from dataclasses import dataclass

from hcs_common.modes import (FAULT_ESTOP, FAULT_FLAGS, SAFE_MODES, TIMEOUT_FLAGS, Mode,
                              flag_names)

REQUESTS = ('IDLE', 'ARMED', 'COMPENSATING', 'HOLD', 'STOP', 'RESET')


@dataclass
class Transition:
    old: Mode
    new: Mode
    reason: str


class ModeMachine:
    """State machine; `update(active)` each period, `request(name)` from the service."""

    def __init__(self):
        self.mode = Mode.IDLE
        self.active = 0          # conditions present now
        self.latched = 0         # causes of the current HOLD/FAULT/STOP, until RESET
        self.reason = 'start'
        self.transitions = 0

    @property
    def flags(self) -> int:
        """What the status reports: active conditions and latched causes."""
        return self.active | self.latched

    def _go(self, new: Mode, reason: str) -> Transition | None:
        if new == self.mode:
            return None
        t = Transition(self.mode, new, reason)
        self.mode = new
        self.reason = reason
        self.transitions += 1
        return t

    def update(self, active: int) -> Transition | None:
        """Apply the automatic transitions for the conditions active now."""
        self.active = int(active)
        if self.active & FAULT_ESTOP:
            self.latched |= FAULT_ESTOP
            return self._go(Mode.STOP, 'E-stop')
        if self.mode == Mode.STOP:
            return None
        faults = self.active & FAULT_FLAGS
        if faults and self.mode != Mode.IDLE:
            self.latched |= faults
            return self._go(Mode.FAULT, 'fault: ' + ', '.join(flag_names(faults)))
        timeouts = self.active & TIMEOUT_FLAGS
        if timeouts and self.mode in (Mode.ARMED, Mode.COMPENSATING):
            self.latched |= timeouts
            return self._go(Mode.HOLD, 'input timeout: ' + ', '.join(flag_names(timeouts)))
        return None

    def request(self, name: str) -> tuple[bool, str]:
        """Operator request; returns (success, message)."""
        req = str(name).strip().upper()
        if req not in REQUESTS:
            return False, f'unknown mode {name!r}; valid: {", ".join(REQUESTS)}'
        cur = self.mode
        blocking = self.active
        why = ', '.join(flag_names(blocking))
        if req == 'STOP':
            self._go(Mode.STOP, 'operator STOP')
            return True, 'STOP (latched until RESET)'
        if req == 'RESET':
            if cur not in SAFE_MODES:
                return True, f'nothing to reset in {cur.name}'
            if blocking:
                return False, f'cannot RESET {cur.name}: cause still present ({why})'
            self.latched = 0
            self._go(Mode.IDLE, 'RESET')
            return True, f'{cur.name} -> IDLE'
        target = Mode[req]
        if target == cur:
            return True, f'already {cur.name}'
        if cur in (Mode.FAULT, Mode.STOP):
            return False, f'{cur.name} is latched: RESET first (when the cause is gone)'
        if target == Mode.HOLD:
            self._go(Mode.HOLD, 'operator HOLD')
            return True, f'{cur.name} -> HOLD'
        if target == Mode.IDLE:
            if cur == Mode.HOLD:
                return False, 'HOLD: RESET (-> IDLE) or re-arm (-> ARMED)'
            self._go(Mode.IDLE, 'operator IDLE')
            return True, f'{cur.name} -> IDLE'
        if target == Mode.ARMED:
            if blocking:
                return False, f'cannot arm: {why}'
            if cur == Mode.HOLD:
                self.latched = 0
            self._go(Mode.ARMED, 'operator ARMED')
            return True, f'{cur.name} -> ARMED'
        # COMPENSATING
        if cur != Mode.ARMED:
            return False, f'COMPENSATING only from ARMED (now {cur.name}): arm first'
        if blocking:
            return False, f'cannot compensate: {why}'
        self._go(Mode.COMPENSATING, 'operator COMPENSATING')
        return True, 'ARMED -> COMPENSATING'
