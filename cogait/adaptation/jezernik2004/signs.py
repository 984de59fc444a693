"""How cogait reads the seed's signs of the active torque, in one place (SEED-NOTES, "Sign of the active torque").

cogait's estimate tau_hat is the active torque itself, positive toward flexion
(:mod:`cogait.estimation.active_torque`). The seed writes one symbol, tau_PAT,ACT, for two things:

- in eq. (6), J = sum |-tau_PAT,ACT(F1, F2) - delta tau|^2, it is the force sensors' estimate, a change
  of the measured drive torque, which eq. (4) makes the active torque's negative. The reference's
  torque change is to match +tau_hat: a spring-like push toward flexion asks for more flexion, whose
  gravity torque (dG/dq positive definite over the gait) grows toward flexion too.
- in eq. (12), delta q_ddot = -M^-1 delta tau_PAT,ACT, cogait reads it as the active torque itself, as in
  eq. (11), so delta q_ddot = -M^-1 tau_hat. Eq. (11) alone would suggest +M^-1 tau_PAT,ACT; the printed
  minus is what makes the law converge: a spring-like push is in phase with the angle error, while an
  amplitude change's acceleration is in anti-phase with its angle change (-omega^2 delta q). Reading
  eq. (12)'s symbol as eq. (6)'s (delta q_ddot = +M^-1 tau_hat, the "open_loop_eq11" option) moves the
  amplitudes away from the patient (README, "Why the seed's forms fall short").

``tests/test_adaptation.py`` checks each sign by the direction it moves a parameter.
"""

#: eq. (6): the sign of tau_hat in the torque change the inverse law and the direct law's offsets seek
TORQUE_TARGET_SIGN = 1.0
#: eq. (12) as printed: the sign of M^-1 tau_hat in the direct law's acceleration change
ACCELERATION_SIGN = -1.0
#: eq. (11)'s last term taken for eq. (12): the sign that diverges, kept to show that it does
EQ11_ACCELERATION_SIGN = 1.0
