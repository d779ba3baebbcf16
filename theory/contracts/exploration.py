"""The input contract of reference/exploration.py (being written)."""
