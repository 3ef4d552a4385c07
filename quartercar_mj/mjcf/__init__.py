"""The MJCF models, installed as package data ``quartercar_mj.mjcf`` (see docs/models.md)."""
