"""Automatic design: specs and the operating range in, a verified nested controller out."""
