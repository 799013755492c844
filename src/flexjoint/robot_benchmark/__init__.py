"""Four-mass robot-axis benchmark (Moberg & Ohr): scenario, simulation, scoring."""
