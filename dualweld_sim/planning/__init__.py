"""Planning: downhand task frames, coordinated (non-master/slave) flange targets, timing."""
