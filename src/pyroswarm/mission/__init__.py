"""Mission: scenarios turned into worlds, the slot loop (the paper's DP, with a value of the future),
drone state, episode metrics."""
