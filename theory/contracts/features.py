"""The input contract of reference/features.py (being written)."""
