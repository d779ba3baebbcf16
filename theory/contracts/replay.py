"""The input contract of reference/replay.py (being written)."""
