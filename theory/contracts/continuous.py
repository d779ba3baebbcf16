"""The input contract of reference/continuous.py (being written)."""
