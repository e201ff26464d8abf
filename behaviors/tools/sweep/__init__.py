"""Robustness sweeps: a skill over many cases on a process pool or Ray (`wbosc sweep`)."""
