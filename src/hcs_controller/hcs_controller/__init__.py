"""Heave-compensation PID controller, safety state machine and CAN drivers."""
