"""Loop shaping: time-domain specs turned into frequency-domain constraints and weights.

* :mod:`.specs` — overshoot, rise/settling time and ramp error -> ζ, Tp0, Sp0,
  ωn, ωc, the system type and ``|S*(0)|`` (the study's section 1.3);
* :mod:`.weights` — WS, WT, WU, the synthesis-ready W1mod/W2mod and the checks
  (1.18), (1.20), (1.22) and NP/RS/RP (1.23)-(1.25);
* :mod:`.notch` — the notch filter from a resonant pole pair (2.25)-(2.27).
"""
