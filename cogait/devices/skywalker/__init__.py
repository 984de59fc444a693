"""The MIT-Skywalker (Artemiadis & Krebs; seed 002): cam-lowered split treadmills that let gravity swing a passive
leg, a gait-phase planner and a Cartesian impedance law that shape heel-strike, stance and toe-off, and a camera
that tracks a red marker on the heel.

Frames (DESIGN.md; SEED-NOTES 002). cogait's world frame has x forward (the walking direction) and z up. The seed's
y is vertical and grows *downward* from the hip (Table 2: heel-strike y_h = 0.90 m, the lowest mid-stance point
y_s0 = 0.95 m, toe-off y_t = 0.80 m), so a seed point (x, y) is cogait's (x, -y) below the hip's height. The seed's
treadmill frame <X_t, Y_t> is the world frame rotated by the inclination phi (eqs. 7 and 14, one rotation in
opposite directions). The cam's follower displacement y = f(theta) (eq. 17) is the treadmill's drop below its raised
(horizontal) position, positive down, as the seed has it.
"""
