"""The input contract of reference/bandits.py (being written)."""
