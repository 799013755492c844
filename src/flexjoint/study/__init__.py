"""The source study's printed data (TOML) and the claim-by-claim reproduction.

* :mod:`flexjoint.study.printed` loads what the study prints (claims, not results);
* :mod:`flexjoint.study.claims` compares computed numbers with them.
"""
