"""The classical control laws (PID, NTSMC, ANTSMC, CCCANTSMC), each on the nominal model
(:mod:`.laws`). Input: the measured state and the reference; output: joint torques."""
