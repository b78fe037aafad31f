"""How narrow a steady force's target is under torque: the final angle a joint ends at, as one
column of a word's steady program (sim.force_program = "steady") is swept.

A network that hears only the word answers with one steady force per joint, so what matters
is the range of forces that still end where the demonstrator ends.  Under torque with dry
friction it is a window with cliffs: a lift holds a level arm for a wide range of outputs,
an opened arm (whose gravity moment about the lift vanishes) for a narrow one, and a lifting
lift either reaches its stop or stalls.  And a composite may need other forces than its
parts: PULL's gripping elbows carry the dragged box, GRAB's do not.  docs/REPRODUCTION.md
quotes these tables.

    python studies/steady_windows.py
"""

from __future__ import annotations

import sys

import numpy as np

from grounding.config.sim import SimConfig
from grounding.learner.lexicon import Lexicon
from grounding.sim.body import OUTPUT_NAMES
from grounding.sim.perform import record
from grounding.sim.programs import program_for
from grounding.sim.world import World

STEPS = 100
LEFT_LIFT = OUTPUT_NAMES.index("left_torso_shoulder")
ELBOWS = [OUTPUT_NAMES.index(f"{side}_upper_arm_forearm") for side in ("left", "right")]
SWEEPS = (("OPEN_LEFT_ARM", np.arange(0.0, 0.201, 0.02)),
          ("CLOSE_LEFT_ARM", np.arange(0.0, 0.301, 0.02)),
          ("MOVE_FORWARD", np.arange(0.0, 0.301, 0.02)),
          ("LIFT_LEFT_ARM", np.arange(0.2, 0.401, 0.02)))


def final(world: World, program: np.ndarray) -> np.ndarray:
    r = record(world, 0, program)
    return np.array(r.angles[-1]) - np.array(r.start)


def main() -> int:
    lexicon = Lexicon.load(None)
    with World(SimConfig(motor="torque", force_program="steady")) as world:
        print("The left lift's change over the action (rad) as its steady output is swept:")
        for word, values in SWEEPS:
            program = program_for(world, [word], STEPS)
            cells = []
            for v in values:
                trial = program.copy()
                trial[:, LEFT_LIFT] = v
                cells.append(f"{v:.2f}: {final(world, trial)[LEFT_LIFT]:+.2f}")
            print(f"  {word} (the demonstrator's {program[0, LEFT_LIFT]:.3f}): "
                  + ", ".join(cells))
        grab = program_for(world, lexicon.basic_parts("GRAB"), STEPS)[0]
        for word in ("PULL", "CARRY"):
            program = program_for(world, lexicon.basic_parts(word), STEPS)
            goal = final(world, program)
            trial = program.copy()
            trial[:, :4] = grab[:4]  # the arms' forces of GRAB, the defining word
            short = goal - final(world, trial)
            print(f"{word}: the demonstrator's elbows {program[0, ELBOWS].round(3).tolist()}, "
                  f"GRAB's {grab[ELBOWS].round(3).tolist()}; with GRAB's arm forces the elbows "
                  f"end {short[ELBOWS].round(2).tolist()} rad short of the demonstrator's")
    return 0


if __name__ == "__main__":
    sys.exit(main())
