"""Faults injected into every Python process of a test, workers included.

A test puts this folder on PYTHONPATH and names the faults in GROUNDING_FAULTS (comma-separated);
Python imports ``sitecustomize`` at start-up, in the CLI process and in every pool worker it
spawns, so a fault reaches code that no in-process patch could.  Nothing here is imported by the
package: production code has no fault hooks.

- ``nan-weight@LR``: the first backprop step taken at learning rate LR writes NaN into an output
  bias, as a diverging learner would.
"""

import os

_faults = [f for f in os.environ.get("GROUNDING_FAULTS", "").split(",") if f]


def _nan_weight(lr_text: str) -> None:
    from grounding.learner import network

    target = float(lr_text)
    backward = network.Network.backward

    def poisoned(self, unit, h, out, target_values, lr):
        backward(self, unit, h, out, target_values, lr)
        if lr == target:
            self._b_o[0] = float("nan")

    network.Network.backward = poisoned


for fault in _faults:
    name, _, arg = fault.partition("@")
    if name == "nan-weight":
        _nan_weight(arg)
    else:
        raise SystemExit(f"unknown fault {fault!r} in GROUNDING_FAULTS")
