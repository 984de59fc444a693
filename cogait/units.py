"""Unit conversion at the edges (CLI, files, reports). Inside cogait everything is SI and radians."""

import math

DEG_PER_RAD = 180.0 / math.pi
RAD_PER_DEG = math.pi / 180.0
GRAVITY_M_S2 = 9.81

