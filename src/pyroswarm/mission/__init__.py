"""Mission: scenarios turned into worlds, the slot loop (myopic DP), drone state, episode metrics."""
