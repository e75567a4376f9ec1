"""Data: episodes from the engine, (Map_t, q_t) -> Map_t+1 pairs, augmentation, dataset files."""
