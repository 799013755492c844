"""Linear analysis of a designed loop: the nested loop's transfer functions,
margins, exact step and ramp metrics, and the Nichols loci of the study."""
