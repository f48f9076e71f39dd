"""Thin front end: train one SB3 agent (contour_env.learn.training; see README, "Train"), or
write an agent in the safe format the leaderboard loads by default (contour_env.learn.safe_agent):
``--convert PATH`` (a trusted SB3 model.zip) or ``--export RUN_DIR AGENT_DIR`` (a finished run)."""

import sys

from contour_env.learn import safe_agent
from contour_env.learn.training import main

if __name__ == "__main__":
    if safe_agent.handles(sys.argv[1:]):
        raise SystemExit(safe_agent.main(sys.argv[1:]))
    raise SystemExit(main())
