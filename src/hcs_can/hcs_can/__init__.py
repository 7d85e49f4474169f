"""CAN for hcs: the codec over config/hcs.dbc (codec) and bus opening and supervision (bus).
sim/ holds the simulation-only loopback relay and its python-can plugins; nothing outside
simulation and tests imports it."""
