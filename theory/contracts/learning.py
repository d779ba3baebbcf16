"""The input contract of reference/learning.py (being written)."""
