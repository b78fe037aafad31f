"""Faults injected into every Python process of a test, workers included.

A test puts this folder on PYTHONPATH and names the faults in GROUNDING_FAULTS (comma-separated);
Python imports ``sitecustomize`` at start-up, in the CLI process and in every pool worker it
spawns, so a fault reaches code that no in-process patch could.  Nothing here is imported by the
package: production code has no fault hooks.

- ``nan-weight@LR``: every control step taken at learning rate LR writes NaN into an output
  bias, as a diverging learner would.
"""

import os

_faults = [f for f in os.environ.get("GROUNDING_FAULTS", "").split(",") if f]


def _nan_weight(lr_text: str) -> None:
    from grounding.learner import kernels

    rate = float(lr_text)
    step = kernels.control_step

    def poisoned(t, w_in_t, b_h, w_out, b_o, *rest):
        ok = step(t, w_in_t, b_h, w_out, b_o, *rest)
        fpar = rest[-2]
        if fpar[2] == rate:  # a step that learns at the poisoned rate
            b_o[0] = float("nan")
        return ok

    kernels.control_step = poisoned


for fault in _faults:
    name, _, arg = fault.partition("@")
    if name == "nan-weight":
        _nan_weight(arg)
    else:
        raise SystemExit(f"unknown fault {fault!r} in GROUNDING_FAULTS")
