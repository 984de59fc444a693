"""Joint-space control steps, generic over devices: PD position control, impedance control with an inner force
loop, the velocity filter, and the Controller interface (:mod:`cogait.control.base`)."""
