"""The design job: a TOML config in, a verified nested velocity/position controller out.

* :mod:`.config` — the config schema and its TOML reader (``flexjoint config`` prints
  the built-in default);
* :mod:`.job` — :func:`~flexjoint.design.job.design_nested`: synthesis, post-processing
  and the Kc search per loop, the nested loop verified on the physics plant;
* :mod:`.output` — ``controller.json``, ``metrics.json``, figures and ``report.html``,
  written as one atomic set.
"""
