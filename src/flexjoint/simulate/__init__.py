"""Time-domain simulation of the nested loop with a torque saturation: exact
piecewise-LTI integration, continuous or sampled controllers, anti-windup schemes
(back-calculation, conditioning, observer form, an LMI-certified gain), and the output files."""
