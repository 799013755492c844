"""flexjoint: robust H-infinity control of flexible robot joints."""

__version__ = "0.1.0"
