"""Errors of training that a user must see as one line (the CLI prints them so)."""


class TrainingError(RuntimeError):
    """Training cannot go on, e.g. a weight became NaN; the message says where."""
