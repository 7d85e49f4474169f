"""Improved genetic algorithm (Sun et al. 4.2) and the asynchronous online PID tuner."""
