"""`grounding demo`: the demonstrator performs words, and we see what moved."""

from __future__ import annotations

import argparse
import json

from . import args as common


def add(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("words", nargs="+", metavar="WORD",
                        help="words of the lexicon (basic or composite), e.g. GRAB CARRY")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument("--lexicon", metavar="FILE", help="lexicon TOML (default: the paper's)")
    common.add_config(parser, preset=False, seed=False)  # its [sim] table sets the world
    parser.add_argument("--gui", action="store_true",
                        help="open pybullet's window (needs a display)")


def run(args: argparse.Namespace) -> int:
    from grounding.learner.lexicon import Lexicon
    from grounding.sim.perform import perform
    from grounding.sim.programs import program_for
    from grounding.sim.world import World

    lexicon = Lexicon.load(args.lexicon)
    config = common.load(args)
    plans = {w.upper(): lexicon.basic_parts(w) for w in args.words}  # fails before the world
    results = {}
    with World(config.sim, gui=args.gui) as world:
        for word, parts in plans.items():
            program = program_for(world, parts, config.curriculum.steps_per_action)
            results[word] = perform(world, 0, program)
    if args.json:
        print(json.dumps({w: r.to_json() for w, r in results.items()}, indent=2))
        return 0
    for word, r in results.items():
        moved = ", ".join(f"{k} {v:+.2f}" for k, v in r.moved.items())
        touch = "+".join(k for k, v in r.forearms_touch_object.items() if v) or "none"
        print(f"{word}: {moved or 'no joint moved'}; base {r.base_forward_m:+.3f} m, "
              f"object {r.object_forward_m:+.3f} m, tilt <= {r.max_base_tilt_deg:.1f} deg, "
              f"forearms touching object: {touch}")
    return 0
