"""Scoring: the leaderboard over the scenario suite (:mod:`.leaderboard`) and the paper
comparison beside its Table 2 (:mod:`.paper`). The top layer: it may import every other room."""
