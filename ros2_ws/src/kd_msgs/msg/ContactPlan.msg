# Contact plan: every contact phase of a motion, any effector order.
string robot                           # robot registry name (e.g. solo12, talos)
ContactPhase[] phases
