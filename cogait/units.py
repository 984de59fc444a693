"""Unit conversion at the edges (CLI, files, reports). Inside cogait everything is SI and radians."""

import math

DEG_PER_RAD = 180.0 / math.pi
RAD_PER_DEG = math.pi / 180.0
GRAVITY_M_S2 = 9.81


def deg_to_rad(x):
    """Degrees -> radians (works on floats and arrays)."""
    return x * RAD_PER_DEG


def rad_to_deg(x):
    """Radians -> degrees (works on floats and arrays)."""
    return x * DEG_PER_RAD
