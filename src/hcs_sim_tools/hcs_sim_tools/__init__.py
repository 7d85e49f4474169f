"""Simulation and test tools: graph runner, device emulators, probes, synthetic bags,
offline evaluation and the scenario mode sequencer. Production packages never import it."""
