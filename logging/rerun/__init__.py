"""Replays and live views of logged steps in rerun."""
