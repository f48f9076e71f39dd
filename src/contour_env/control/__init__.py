"""The classical control laws (PID, NTSMC, ANTSMC, CCCANTSMC), each on the nominal model
(:mod:`.laws`), and the shipped named configurations such as ``CCCANTSMC-tuned`` (:mod:`.named`).
Input: the measured state and the reference; output: joint torques."""
