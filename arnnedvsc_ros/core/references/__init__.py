"""The reference trajectories and the identification excitations."""
