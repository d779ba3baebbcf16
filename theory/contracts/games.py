"""The input contract of reference/games.py (being written)."""
