"""Time-domain simulation of the nested loop with a torque saturation: exact
piecewise-LTI integration, continuous or sampled controllers, and the output files."""
