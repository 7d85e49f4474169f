"""The heave-compensation control law (PID eq. 15, setpoint, feedforward, valve map), the
safety state machine and watchdogs, and the controller node."""
