"""Seeing it: meshcat replays and the paper-style figures."""
