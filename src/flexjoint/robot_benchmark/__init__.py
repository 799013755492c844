"""The four-mass robot-axis benchmark (Moberg and Ohr): plants and model sets,
scenario, exact closed-loop simulation, scoring and an H-infinity design for it."""
