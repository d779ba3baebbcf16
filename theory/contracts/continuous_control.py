"""The input contract of reference/continuous_control.py (being written)."""
