"""Simulated electronic throttle body: parameter sets, plant core, T-S model, node."""
