"""Linear analysis of a designed loop: the nested loop's transfer functions,
margins, exact step and ramp metrics (one system, or many at once from their
modal form: :mod:`.modal`), and the Nichols loci of the study."""
