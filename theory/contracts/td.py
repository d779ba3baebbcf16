"""The input contract of reference/td.py (being written)."""
