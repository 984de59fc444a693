"""Anthropometry: segment parameters of a person, and orthosis + patient leg combinations."""

from cogait.body.anthropometry import Person, leg_segments, seed_rule_leg_segments
from cogait.body.segments import LegSegments, Segment

__all__ = ["LegSegments", "Person", "Segment", "leg_segments", "seed_rule_leg_segments"]
