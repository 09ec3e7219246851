"""Whole runs offline: the closed loop, the compiled fast path, the plant scenarios, divergence
checks, metrics and events."""
