"""The input contract of reference/dqn.py (being written)."""
