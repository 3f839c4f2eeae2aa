"""Sweeps and the robustness battery: one pure run function, a local process pool and a Ray
backend, resumable result tables."""
