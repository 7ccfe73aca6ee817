"""Reactionless 3-RRR: auxiliary-parallelogram leg design, counter-rotations, verification."""
