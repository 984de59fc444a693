"""cogait: patient-cooperative control of gait-rehabilitation robots.

Layers (lower never imports higher): body, gait, models < control, estimation, adaptation, patient
< devices < sim < cli. See the README for the map.
"""

__version__ = "0.1.0"
