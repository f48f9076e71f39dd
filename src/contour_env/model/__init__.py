"""What the world is and how it is measured: the arm (:mod:`.plant`), the contours
(:mod:`.contours`), what the world does to the arm (:mod:`.world`: disturbances, faults,
sensing, actuation), the seeded randomness (:mod:`.rng`), the scenarios that compose them
(:mod:`.scenarios`) and the one definition of every score (:mod:`.metrics`).

Nothing here knows about controllers, engines, Gymnasium or SB3.
"""
