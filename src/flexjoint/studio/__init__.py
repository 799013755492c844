"""flexjoint studio: an interactive H-infinity designer in the browser (``flexjoint studio``).

* :mod:`.state` — the studio's state (a design config mapping plus view settings),
  its TOML file, its URL form and the controls that edit it;
* :mod:`.compute` — state -> every plot's data and the verdicts, without any UI
  import (:mod:`.timeresp` the velocity loop's time responses, :mod:`.envelope`
  the robustness envelope on the batch engine);
* :mod:`.exports` — controller.json, C header, config and report bytes for downloads;
* :mod:`.app` — the Panel (Bokeh) application; the only module importing panel.

See ``docs/studio.md``.
"""
