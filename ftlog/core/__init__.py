"""The core of every stage: the trial schema, units, time bases, pose, peg geometry and plain checks."""
