"""The four-mass robot-axis benchmark (Moberg and Ohr): plants and model sets,
scenario, exact closed-loop simulation (with an optional anti-windup gain), scoring,
an H-infinity design for it and flexjoint's benchmark record."""
