"""Thin front end: train one SB3 agent (contour_env.learn.training; see README, "Train"), or
write an agent in the safe format the leaderboard loads by default (contour_env.learn.safe_agent):
``--convert PATH`` (a trusted SB3 model.zip) or ``--export RUN_DIR AGENT_DIR`` (a finished run)."""

import sys

from contour_env.learn import safe_agent
from contour_env.learn.training import main

if __name__ == "__main__":
    argv = sys.argv[1:]
    if safe_agent.handles(argv):
        raise SystemExit(safe_agent.main(argv))
    try:
        status = main()
    finally:
        if "-h" in argv or "--help" in argv:  # the safe-format options, after training's
            print()
            safe_agent.build_parser().print_help()
    raise SystemExit(status)
