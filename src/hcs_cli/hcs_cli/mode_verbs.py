"""The operator's mode verbs and the SetMode request each sends (the names of
hcs_controller.modes.REQUESTS)."""
MODE_VERBS = {'arm': 'ARMED', 'compensate': 'COMPENSATING', 'hold': 'HOLD', 'stop': 'STOP',
              'reset': 'RESET', 'idle': 'IDLE'}
