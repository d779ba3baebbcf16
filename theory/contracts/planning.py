"""The input contract of reference/planning.py (being written)."""
