"""The imitation algorithm (section 2.2): the teaching input for the network.

    f(t+1) = f(t) + g(x(t), y(t)),   g = alpha * tanh(beta * (x - y))

with x the demonstrator's and y the imitator's joint angles and f the imitator's motor output.
The paper prints g as alpha * (2 / (1 + exp(-2 beta (x - y)))) - 1, whose bracket would give
-0.5 at x = y; the intended alpha * tanh(beta (x - y)) is what is used (DESIGN.md).  The
estimate is kept inside the output range [-1, 1] of the bipolar units (``imitation.clamp_target``,
a departure: the paper does not bound it).
"""

from __future__ import annotations

import math


def imitation_target(output: list[float], demonstrator: list[float], imitator: list[float],
                     alpha: float, beta: float, clamp: bool = True) -> list[float]:
    tanh = math.tanh
    target = [f + alpha * tanh(beta * (x - y))
              for f, x, y in zip(output, demonstrator, imitator, strict=True)]
    if not clamp:
        return target
    return [1.0 if t > 1.0 else -1.0 if t < -1.0 else t for t in target]
