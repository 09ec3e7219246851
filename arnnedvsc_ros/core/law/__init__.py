"""The control laws: DVSC, ARNNEDVSC, their compiled kernel and sliding surface, the PI baseline."""
