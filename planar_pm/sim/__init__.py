"""Simulation: friction, the closed-chain plant, references, the run loop and its result."""
